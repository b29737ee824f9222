# Eight virtual cameras on a 35-degree arc around the scene, each with its
# own start offset and a little timing jitter: an unsynchronized rig.
version: 1
name: virtual-8cam-arc
recording:
  codec: raw            # fixed-size raw frames, one append-only file per camera
  layout: per-camera    # <take>/<camera id>/{frames.raw,journal.tsj}
  queue_depth: 16       # frames buffered per camera before frames are dropped
  min_free_mb: 1024     # stop cleanly below this much free disk
defaults:
  backend: virtual
  device: scene
  format: bgr8
  size: [960, 540]
  rate: 30
  exposure_us: 10000
  options:
    seed: 7
    layout: arc
    step_deg: 5         # degrees between neighbouring cameras
    radius_m: 4
    jitter_us: 300
# Options merge with the defaults' options key by key.
cameras:
  - { id: cam0, position: 0, options: { start_offset_ms: 0.0 } }
  - { id: cam1, position: 1, options: { start_offset_ms: 4.1 } }
  - { id: cam2, position: 2, options: { start_offset_ms: 11.7 } }
  - { id: cam3, position: 3, options: { start_offset_ms: 2.9 } }
  - { id: cam4, position: 4, options: { start_offset_ms: 20.3 } }
  - { id: cam5, position: 5, options: { start_offset_ms: 7.6 } }
  - { id: cam6, position: 6, options: { start_offset_ms: 15.2 } }
  - { id: cam7, position: 7, options: { start_offset_ms: 26.8 } }
