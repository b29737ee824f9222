# Two small, unpaced virtual cameras (frames as fast as they render): a rig
# for trying the recorder and the take tools in a second.
version: 1
name: virtual-2cam-test
defaults:
  backend: virtual
  format: bgr8
  size: [320, 240]
  rate: 30
  options: { seed: 3, layout: line, paced: false }
cameras:
  - { id: left, position: 0 }
  - { id: right, position: 1, format: mono8, options: { start_offset_ms: 12.5 } }
