# Live viewer (services/viewer): a Foxglove WebSocket server for the running system (docs/viewer.md).
address: 127.0.0.1            # this machine only; another address is an explicit choice (docs/viewer.md)
port: 8765                    # foxglove_bridge's default
image_rate_hz: 10             # camera frames per second, at most (0 = none)
stream_rate_hz: 30            # state, command, features, telemetry: messages per channel and second, at most
scene_rate_hz: 10             # 3-D scene and transform updates per second, at most
jpeg_quality: 80
image_downsample: 2           # camera pixels per sent pixel, per axis: 640 x 480 goes out as 320 x 240 (1 = full size)
max_trajectory_points: 2000
trajectory_spacing_m: 0.005
max_client_backlog_kib: 4096  # a client that falls this far behind misses messages; the flight never waits
throttle_at_source: true      # writers drop what the viewer would thin before sending it (docs/viewer.md)
niceness: 10                  # all the viewer's threads and, as up.sh starts it, its session's autogroup: the services get the larger share of busy CPUs (docs/viewer.md)
