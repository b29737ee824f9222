version: 1
name: bad
defaults: { backend: virtual, format: bgr8, size: [16, 16], rate: 30, options: { paced: false } }
cameras:
