# Camera service (services/camera). Definitions of every feature: docs/features.md.
intrinsics:
  width_px: 640
  height_px: 480
  hfov_deg: 90                  # finds a 0.2 m marker out to 4.5 m (shared/notes/platform.md)
mount:
  offset_B: [0.02, 0.0, 0.01]   # optical centre in the body frame [m]
  pitch_down_deg: 0.0
render:
  texture_px_per_cell: 128
  supersample_below_cell_px: 12 # 2x2 supersampling for small (minified) markers
  background_scale: 0.125       # the room is ray-cast at 1/8 resolution and upsampled
  noise_std: 2.0                # grey levels; seeded per episode
  exposure_jitter: 0.03
  board_albedo_white: 235
  board_albedo_black: 20
detector:                       # OpenCV 4.6 ArUco, tuned on this machine
  corner_refinement_win_px: 2
  perspective_remove_px_per_cell: 8
  perspective_remove_ignored_margin: 0.3
  adaptive_thresh_win_min_px: 3
  adaptive_thresh_win_max_px: 23
  adaptive_thresh_win_step_px: 10
  track_roi: true
  roi_growth: 0.5
  downscale_above_px: 180
events:                         # ESIM-like events and the time-surface motion vector
  contrast_threshold: 0.15
  tau_s: 0.08
  flow_scale_px_per_s: 320
  roi_margin_px: 24
  downsample: 2
  correlation_px: 64
  min_correlation: 0.05
features:
  hold_tau_s: 0.4               # lost marker: dx, dy, s, gx, gy decay with this constant
image:
  max_rate_hz: 10               # camera_image samples per wall-clock second (0 = none)
  downsample: 1
