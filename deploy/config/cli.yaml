# Operator CLI (spikeservo). Waits, in seconds, before a command gives up with exit code 3.
connect_timeout_s: 5.0   # physics must be discovered within this
ack_timeout_s: 5.0       # physics must acknowledge a request or a source selection
start_timeout_s: 5.0     # physics must report that the episode started
status_listen_s: 1.0     # `spikeservo status` collects node reports this long
