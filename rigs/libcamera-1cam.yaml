# One camera through libcamera (a CSI sensor on an embedded board, or a
# UVC camera through libcamera's simple pipeline). Put the camera's
# libcamera id into device: (`timeslice cameras --backend libcamera` lists
# them). Raw Bayer straight from the sensor is bayer_rggb8 (SRGGB8).
version: 1
name: libcamera-1cam
recording:
  codec: raw
  queue_depth: 16
cameras:
  - id: csi0
    backend: libcamera
    device: /base/soc/i2c0mux/i2c@1/imx477@1a
    format: bayer_rggb8
    size: [2028, 1080]
    rate: 30
    position: 0
    options: { buffers: 4, timeout_ms: 2000 }
