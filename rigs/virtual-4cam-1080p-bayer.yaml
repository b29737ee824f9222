# Four virtual cameras at 1080p30 delivering 8-bit Bayer (RGGB), written raw:
# the throughput rig of bench/capture_bench (about 250 MB/s in all).
version: 1
name: virtual-4cam-1080p-bayer
recording:
  codec: raw
  layout: per-camera
  queue_depth: 32
  min_free_mb: 2048
defaults:
  backend: virtual
  device: scene
  format: bayer_rggb8
  size: [1920, 1080]
  rate: 30
  options:
    seed: 11
    layout: line
    spacing_m: 0.15     # metres between neighbouring cameras
    jitter_us: 200
cameras:
  - { id: cam0, position: 0, options: { start_offset_ms: 0.0 } }
  - { id: cam1, position: 1, options: { start_offset_ms: 9.5 } }
  - { id: cam2, position: 2, options: { start_offset_ms: 3.3 } }
  - { id: cam3, position: 3, options: { start_offset_ms: 17.0 } }
