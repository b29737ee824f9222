version: 1
name: pos
defaults: { backend: virtual, format: bgr8, size: [16, 16], rate: 30 }
cameras:
  - { id: a, position: left }
