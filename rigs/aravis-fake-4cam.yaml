# Four GigE Vision / USB3 Vision cameras through Aravis. As shipped it points
# at Aravis' own fakes, so it runs without hardware:
#   - cam0 is arv-fake-gv-camera-0.8, a real GigE Vision simulator; start it
#     first with:  arv-fake-gv-camera-0.8 -i 127.0.0.1
#   - cam1..cam3 are Aravis' in-process fake camera (its Fake interface).
# For real cameras put their IP address or device id (see `timeslice cameras
# --backend aravis`) into device:.
version: 1
name: aravis-fake-4cam
recording:
  codec: raw
  queue_depth: 32
  min_free_mb: 1024
defaults:
  backend: aravis
  format: mono8
  size: [640, 480]
  rate: 25
  exposure_us: 10000
  options:
    timeout_ms: 1000    # no frame for this long: the camera is recorded as lost
    buffers: 16
cameras:
  - { id: cam0, device: 127.0.0.1, position: 0 }
  - { id: cam1, device: Fake_1, position: 1 }
  - { id: cam2, device: Fake_1, position: 2 }
  - { id: cam3, device: Fake_1, position: 3 }
