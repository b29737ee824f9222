# Two USB (UVC) webcams through V4L2 mmap streaming. YUYV is preferred and
# MJPEG used otherwise (options: fourcc: MJPG to force it); frames carry the
# driver's buffer timestamps (CLOCK_MONOTONIC) and sequence numbers.
version: 1
name: v4l2-2cam-usb
recording:
  codec: raw
  queue_depth: 16
defaults:
  backend: v4l2
  format: bgr8
  size: [1280, 720]
  rate: 30
  options: { buffers: 4, timeout_ms: 2000 }
cameras:
  - { id: left, device: /dev/video0, position: 0 }
  - { id: right, device: /dev/video2, position: 1, options: { fourcc: MJPG } }
