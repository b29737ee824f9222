# rigs/virtual-8cam-flash.yaml with photographs instead of procedural noise:
# eight unsynchronized virtual cameras at 25 fps on a 28-degree arc, each
# starting 0-40 ms after the first, and a 60 ms flash at 400 ms; the
# background and the panels show the photos of Debian's opencv-doc package
# (`textures: opencv-doc`; a list of image files works as well), so the clips
# look like footage. Without the package the cameras fail to open, naming
# the missing file.
version: 1
name: virtual-8cam-photo
recording:
  codec: raw
  queue_depth: 32
  min_free_mb: 256
defaults:
  backend: virtual
  device: scene
  format: bgr8
  size: [320, 180]
  rate: 25
  options:
    seed: 11
    objects: 4
    layout: arc
    step_deg: 4         # degrees between neighbouring cameras
    radius_m: 4
    textures: opencv-doc  # or [/path/background.jpg, /path/panel.jpg, ...]
    flash: [400]        # onsets in ms on the scene clock
    flash_ms: 60
    flash_gain: 0.5
    paced: false        # render as fast as possible (no real-time pacing)
# No exposure_us: the shutter is open for the whole frame interval, so a
# frame that straddles the flash is partly lit.
cameras:
  - { id: cam0, position: 0, options: { start_offset_ms: 0.0 } }
  - { id: cam1, position: 1, options: { start_offset_ms: 27.3 } }
  - { id: cam2, position: 2, options: { start_offset_ms: 8.9 } }
  - { id: cam3, position: 3, options: { start_offset_ms: 35.6 } }
  - { id: cam4, position: 4, options: { start_offset_ms: 14.2 } }
  - { id: cam5, position: 5, options: { start_offset_ms: 39.1 } }
  - { id: cam6, position: 6, options: { start_offset_ms: 3.7 } }
  - { id: cam7, position: 7, options: { start_offset_ms: 21.5 } }
