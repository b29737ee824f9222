# Two cameras replayed from recorded footage: a video file (decoded through
# FFmpeg; frames keep their presentation timestamps and the sound track is
# saved beside them as audio.wav for time alignment) and a folder of images
# with timestamps.csv ("file,timestamp_ns" per line).
version: 1
name: file-2cam
recording:
  codec: raw
  queue_depth: 16
cameras:
  - id: left
    backend: file
    device: footage/left.mp4      # relative to where timeslice runs
    format: bgr8
    size: [1280, 720]             # frames are scaled to this size
    rate: 30                      # nominal; frames come at their own timestamps
    position: 0
    options: { paced: true }      # false: as fast as they decode
  - id: right
    backend: file
    device: footage/right-frames  # holds timestamps.csv and the images it names
    format: bgr8
    size: [1280, 720]
    rate: 30
    position: 1
