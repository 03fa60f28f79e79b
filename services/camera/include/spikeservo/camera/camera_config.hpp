#pragma once
// Camera service configuration (deploy/config/camera.yaml). Definitions: docs/features.md.

#include "spikeservo/common/config.hpp"

#include <Eigen/Core>

namespace spikeservo::camera {

struct IntrinsicsConfig {
  int width_px = 640;
  int height_px = 480;
  // Horizontal field of view; fx = fy = (width/2) / tan(hfov/2), principal point at the image
  // centre ((width-1)/2, (height-1)/2). 90 deg at 640x480 finds a 0.2 m marker out to 4.5 m
  // on this machine (shared/notes/platform.md).
  double hfov_deg = 90.0;

  template <class V>
  void visit(V& v) {
    v("width_px", width_px);
    v("height_px", height_px);
    v("hfov_deg", hfov_deg);
  }
  void validate(const config::Checker& at) const;
};

// The camera is rigidly mounted on the body, looking along +x_B.
struct MountConfig {
  Eigen::Vector3d offset_B{0.02, 0.0, 0.01};  // optical centre in B [m]
  double pitch_down_deg = 0.0;                // tilt of the optical axis below +x_B

  template <class V>
  void visit(V& v) {
    v("offset_B", offset_B);
    v("pitch_down_deg", pitch_down_deg);
  }
  void validate(const config::Checker& at) const;
};

struct RenderConfig {
  int texture_px_per_cell = 128;      // board texture resolution at the finest mip level
  // Below this many image pixels per marker cell the board is rendered 2x2 supersampled
  // (minified texture: aliasing); above, a 1x bilinear warp of a finer level is already smooth.
  double supersample_below_cell_px = 12.0;
  double background_scale = 0.125;    // the background is ray-cast at this fraction of the resolution
  double noise_std = 2.0;             // Gaussian pixel noise [grey levels], seeded per episode; 0 = off
  double exposure_jitter = 0.03;      // per-frame gain in [1 - j, 1 + j], seeded; 0 = off
  double board_albedo_white = 235.0;  // grey level of the white board under the scene light
  double board_albedo_black = 20.0;

  template <class V>
  void visit(V& v) {
    v("texture_px_per_cell", texture_px_per_cell);
    v("supersample_below_cell_px", supersample_below_cell_px);
    v("background_scale", background_scale);
    v("noise_std", noise_std);
    v("exposure_jitter", exposure_jitter);
    v("board_albedo_white", board_albedo_white);
    v("board_albedo_black", board_albedo_black);
  }
  void validate(const config::Checker& at) const;
};

// ArUco detector parameters tuned on this machine (shared/notes/platform.md): sub-pixel corner
// refinement with a 2 px window (5 px gave up to 4.5 px error on small markers), and
// perspective removal at 8 px per cell with a 0.3 margin (helps at range).
struct DetectorConfig {
  int corner_refinement_win_px = 2;
  int perspective_remove_px_per_cell = 8;
  double perspective_remove_ignored_margin = 0.3;
  int adaptive_thresh_win_min_px = 3;
  int adaptive_thresh_win_max_px = 23;
  int adaptive_thresh_win_step_px = 10;
  // Search first near the last detection (bounding box grown by this fraction), then, if that
  // fails, the whole frame.
  bool track_roi = true;
  double roi_growth = 0.5;
  // Markers larger than this (side, px) are found at half resolution and refined at full.
  double downscale_above_px = 180.0;

  template <class V>
  void visit(V& v) {
    v("corner_refinement_win_px", corner_refinement_win_px);
    v("perspective_remove_px_per_cell", perspective_remove_px_per_cell);
    v("perspective_remove_ignored_margin", perspective_remove_ignored_margin);
    v("adaptive_thresh_win_min_px", adaptive_thresh_win_min_px);
    v("adaptive_thresh_win_max_px", adaptive_thresh_win_max_px);
    v("adaptive_thresh_win_step_px", adaptive_thresh_win_step_px);
    v("track_roi", track_roi);
    v("roi_growth", roi_growth);
    v("downscale_above_px", downscale_above_px);
  }
  void validate(const config::Checker& at) const;
};

// ESIM-like event simulation and the time-surface motion vector.
struct EventConfig {
  double contrast_threshold = 0.15;  // log-intensity step per event (ESIM's typical 0.1-0.5)
  double tau_s = 0.08;               // time-surface decay constant
  double flow_scale_px_per_s = 320;  // image speed [frame px/s] that maps to |g| = 1 (half the width per second)
  int roi_margin_px = 24;            // events are simulated in the marker's box plus this margin [frame px]
  int downsample = 2;                // frame pixels per event-sensor pixel, per axis
  int correlation_px = 64;           // the surfaces are phase-correlated on an n x n grid
  double min_correlation = 0.05;     // below this peak response there is no motion estimate

  template <class V>
  void visit(V& v) {
    v("contrast_threshold", contrast_threshold);
    v("tau_s", tau_s);
    v("flow_scale_px_per_s", flow_scale_px_per_s);
    v("roi_margin_px", roi_margin_px);
    v("downsample", downsample);
    v("correlation_px", correlation_px);
    v("min_correlation", min_correlation);
  }
  void validate(const config::Checker& at) const;
};

struct FeatureConfig {
  // While the marker is lost, dx, dy and s hold their last values, decaying with this constant.
  double hold_tau_s = 0.4;

  template <class V>
  void visit(V& v) {
    v("hold_tau_s", hold_tau_s);
  }
  void validate(const config::Checker& at) const;
};

struct ImageTopicConfig {
  double max_rate_hz = 10.0;  // wall-clock cap on camera_image samples; 0 = never publish
  int downsample = 1;         // integer reduction of the published frame

  template <class V>
  void visit(V& v) {
    v("max_rate_hz", max_rate_hz);
    v("downsample", downsample);
  }
  void validate(const config::Checker& at) const;
};

struct CameraConfig {
  IntrinsicsConfig intrinsics;
  MountConfig mount;
  RenderConfig render;
  DetectorConfig detector;
  EventConfig events;
  FeatureConfig features;
  ImageTopicConfig image;

  template <class V>
  void visit(V& v) {
    v("intrinsics", intrinsics);
    v("mount", mount);
    v("render", render);
    v("detector", detector);
    v("events", events);
    v("features", features);
    v("image", image);
  }
  void validate(const config::Checker& at) const;
};

}  // namespace spikeservo::camera
