version: 1
name: bad
recording: { codec: h265 }
defaults: { backend: virtual, format: bgr8, size: [16, 16], rate: 30, options: { paced: false } }
cameras:
  - { id: a }
