#include "spikeservo/camera/camera_config.hpp"

namespace spikeservo::camera {

void IntrinsicsConfig::validate(const config::Checker& at) const {
  at.in_range("width_px", width_px, 32, 4096);
  at.in_range("height_px", height_px, 32, 4096);
  at.in_range("hfov_deg", hfov_deg, 10.0, 170.0);
}

void MountConfig::validate(const config::Checker& at) const {
  at.require(offset_B.allFinite() && offset_B.norm() < 0.5, "offset_B", "must be finite and within 0.5 m of the centre of mass");
  at.in_range("pitch_down_deg", pitch_down_deg, -60.0, 60.0);
}

void RenderConfig::validate(const config::Checker& at) const {
  at.in_range("texture_px_per_cell", texture_px_per_cell, 8, 512);
  at.non_negative("supersample_below_cell_px", supersample_below_cell_px);
  at.in_range("background_scale", background_scale, 0.01, 1.0);
  at.in_range("noise_std", noise_std, 0.0, 64.0);
  at.in_range("exposure_jitter", exposure_jitter, 0.0, 0.5);
  at.in_range("board_albedo_white", board_albedo_white, 0.0, 255.0);
  at.in_range("board_albedo_black", board_albedo_black, 0.0, 255.0);
  at.require(board_albedo_white > board_albedo_black + 20.0, "board_albedo_white",
             "must exceed board_albedo_black by more than 20 grey levels");
}

void DetectorConfig::validate(const config::Checker& at) const {
  at.in_range("corner_refinement_win_px", corner_refinement_win_px, 1, 15);
  at.in_range("perspective_remove_px_per_cell", perspective_remove_px_per_cell, 2, 32);
  at.in_range("perspective_remove_ignored_margin", perspective_remove_ignored_margin, 0.0, 0.45);
  at.in_range("adaptive_thresh_win_min_px", adaptive_thresh_win_min_px, 3, 99);
  at.in_range("adaptive_thresh_win_max_px", adaptive_thresh_win_max_px, adaptive_thresh_win_min_px, 199);
  at.in_range("adaptive_thresh_win_step_px", adaptive_thresh_win_step_px, 1, 199);
  at.in_range("roi_growth", roi_growth, 0.0, 10.0);
  at.non_negative("downscale_above_px", downscale_above_px);
}

void EventConfig::validate(const config::Checker& at) const {
  at.in_range("contrast_threshold", contrast_threshold, 0.01, 2.0);
  at.positive("tau_s", tau_s);
  at.positive("flow_scale_px_per_s", flow_scale_px_per_s);
  at.in_range("roi_margin_px", roi_margin_px, 0, 512);
  at.in_range("downsample", downsample, 1, 8);
  at.in_range("correlation_px", correlation_px, 16, 512);
  at.in_range("min_correlation", min_correlation, 0.0, 1.0);
}

void FeatureConfig::validate(const config::Checker& at) const { at.positive("hold_tau_s", hold_tau_s); }

void ImageTopicConfig::validate(const config::Checker& at) const {
  at.in_range("max_rate_hz", max_rate_hz, 0.0, 1000.0);
  at.in_range("downsample", downsample, 1, 16);
}

void CameraConfig::validate(const config::Checker& at) const {
  intrinsics.validate(at.at("intrinsics"));
  mount.validate(at.at("mount"));
  render.validate(at.at("render"));
  detector.validate(at.at("detector"));
  events.validate(at.at("events"));
  features.validate(at.at("features"));
  image.validate(at.at("image"));
}

}  // namespace spikeservo::camera
