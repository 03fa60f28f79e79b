#pragma once
// The camera core: State -> rendered view -> ArUco detection -> events -> Features. DDS-free;
// the camera node and the in-process harness drive it the same way, one State at a time.

#include "spikeservo/camera/aruco_detector.hpp"
#include "spikeservo/camera/camera_config.hpp"
#include "spikeservo/camera/event_simulator.hpp"
#include "spikeservo/camera/feature_extractor.hpp"
#include "spikeservo/camera/pinhole_camera.hpp"
#include "spikeservo/camera/scene_renderer.hpp"
#include "spikeservo/common/episode_tracker.hpp"
#include "spikeservo/common/types.hpp"
#include "spikeservo/common/world_config.hpp"

#include <cstdint>
#include <optional>

namespace spikeservo::camera {

struct FrameTiming {
  double render_s = 0.0;
  double detect_s = 0.0;
  double features_s = 0.0;  // events, time surface and the observation
  double total_s = 0.0;
};

class CameraPipeline {
 public:
  CameraPipeline(const WorldConfig& world, const CameraConfig& config);

  // Starts over: forgets the event history and the hold state; seeds the noise from `episode_seed`.
  void reset(std::uint64_t episode_seed);
  // The observation for State(k). A State that begins an episode (EpisodeTracker: another id, or
  // step 0) resets first, seeded from the State's own episode context; within an episode, States
  // must come in order.
  const FeatureVector& process(const VehicleState& state);

  [[nodiscard]] const cv::Mat& frame() const { return renderer_.frame(); }
  [[nodiscard]] const std::optional<MarkerDetection>& detection() const { return detection_; }
  [[nodiscard]] const FrameTiming& timing() const { return timing_; }
  [[nodiscard]] std::uint32_t last_event_count() const { return events_last_; }
  [[nodiscard]] const PinholeCamera& camera() const { return camera_; }
  [[nodiscard]] const SceneRenderer& renderer() const { return renderer_; }
  [[nodiscard]] const EventSimulator& events() const { return events_; }

 private:
  const WorldConfig& world_;
  const CameraConfig& cfg_;
  PinholeCamera camera_;
  SceneRenderer renderer_;
  ArucoDetector detector_;
  EventSimulator events_;
  FeatureExtractor extractor_;
  std::optional<MarkerDetection> detection_;
  std::optional<cv::Rect> track_roi_;
  FeatureVector features_;
  FrameTiming timing_;
  EpisodeTracker episode_;
  std::uint32_t events_last_ = 0;
};

}  // namespace spikeservo::camera
