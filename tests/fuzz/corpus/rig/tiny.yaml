version: 1
name: tiny
defaults:
  backend: virtual
  format: bgr8
  size: [16, 16]
  rate: 30
  options: { seed: 3, layout: line, paced: false }
cameras:
  - { id: left, position: 0 }
  - { id: right, position: 1, format: mono8 }
