#pragma once
// Renders the onboard camera's grey-level view: a textured room (floor, walls, ceiling) and the
// ArUco board, anti-aliased, with optional seeded noise and exposure jitter.
//
// Cost control ("re-render only what changes"): the room is ray-cast at a fraction of the
// resolution and upsampled (it is smooth by design, and skipped when the board covers the whole
// frame). A large board (cells of supersample_below_cell_px or more) is drawn as exact
// anti-aliased polygons: the board, the black square, and the white data regions as seamless
// outlines. A small board is warped inside its box from the mip level of its texture that matches
// its size, 2x2 supersampled (minified texture). The result depends only on the pose and the
// episode seed.

#include "spikeservo/camera/camera_config.hpp"
#include "spikeservo/camera/pinhole_camera.hpp"
#include "spikeservo/common/rng.hpp"
#include "spikeservo/common/world_config.hpp"

#include <opencv2/core.hpp>

#include <array>
#include <optional>
#include <vector>

namespace spikeservo::camera {

struct BoardProjection {
  std::array<cv::Point2d, 4> corners;  // projected board corners TL, TR, BR, BL [px]
  cv::Rect box;                        // their bounding box clipped to the image (empty: not in view)
  int mip_level = 0;
  int supersample = 1;
};

class SceneRenderer {
 public:
  SceneRenderer(const WorldConfig& world, const CameraConfig& config, const PinholeCamera& camera);

  // Seeds the per-frame noise offsets and exposure jitter of an episode.
  void reset(std::uint64_t camera_seed);
  // Renders the view from `pose`; the returned image stays valid until the next call.
  const cv::Mat& render(const CameraPose& pose);

  // The board as the last render() placed it (nullopt: behind the camera or out of view).
  [[nodiscard]] const std::optional<BoardProjection>& board() const { return board_; }
  [[nodiscard]] const cv::Mat& frame() const { return frame_; }
  // Board texture pixels per marker cell at mip level 0, and the marker square's position in it.
  [[nodiscard]] int texture_size_px() const { return mips_.front().cols; }

 private:
  void render_room(const CameraPose& pose);
  void render_board();
  void apply_sensor_effects();

  const WorldConfig& world_;
  const CameraConfig& cfg_;
  const PinholeCamera& camera_;
  std::vector<cv::Mat> mips_;  // board texture pyramid, level 0 finest
  int quiet_px_ = 0;           // quiet-zone width at level 0 [texels]
  std::vector<std::vector<cv::Point>> white_outlines_;  // white data regions, marker cell corners
  std::vector<std::vector<cv::Point>> outline_px_;      // the same in the image (scratch)
  cv::Mat frame_;              // CV_8UC1, full resolution
  cv::Mat room_small_;         // low-resolution room
  cv::Mat supersampled_;       // scratch for small boards
  cv::Mat noise_pos_, noise_neg_;  // CV_8UC1 positive / negative parts of a Gaussian tile, 2x the frame
  cv::Mat gain_lut_;
  std::optional<BoardProjection> board_;
  Rng rng_{0};
  double gain_ = 1.0;
  cv::Point noise_offset_{0, 0};
};

}  // namespace spikeservo::camera
