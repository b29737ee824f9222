# Four virtual cameras delivering 8-bit Bayer (RGGB), stored losslessly as
# FFV1: one intra-only packet per frame in <camera>/frames.ffv1, about a
# quarter of the raw bytes on the virtual scene. Encoding costs CPU (one
# 1080p frame takes a core some tens of milliseconds), so this rig runs at
# 960x540; see README "Capture" for the 1080p figures.
version: 1
name: virtual-4cam-ffv1
recording:
  codec: ffv1           # lossless FFV1 through libavcodec (raw: fixed-size raw frames)
  layout: per-camera    # <take>/<camera id>/{frames.ffv1,journal.tsj}
  queue_depth: 32
  min_free_mb: 1024
defaults:
  backend: virtual
  device: scene
  format: bayer_rggb8
  size: [960, 540]
  rate: 30
  options:
    seed: 11
    layout: arc
    step_deg: 5
    radius_m: 4
    jitter_us: 200
cameras:
  - { id: cam0, position: 0, options: { start_offset_ms: 0.0 } }
  - { id: cam1, position: 1, options: { start_offset_ms: 9.5 } }
  - { id: cam2, position: 2, options: { start_offset_ms: 3.3 } }
  - { id: cam3, position: 3, options: { start_offset_ms: 17.0 } }
