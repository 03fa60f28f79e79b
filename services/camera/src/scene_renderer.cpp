#include "spikeservo/camera/scene_renderer.hpp"

#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <stdexcept>

namespace spikeservo::camera {

namespace {

cv::Mat make_board_texture(const MarkerConfig& m, const RenderConfig& r) {
  const double cell_m = m.side_m / 6.0;  // 4x4 data bits + a one-cell black border each side
  const int marker_px = 6 * r.texture_px_per_cell;
  const int quiet_px = static_cast<int>(std::lround(m.quiet_zone_m / cell_m * r.texture_px_per_cell));
  const int size = marker_px + 2 * quiet_px;
  cv::Mat marker;
  const auto dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
  cv::aruco::drawMarker(dict, m.id, marker_px, marker, 1);
  cv::Mat board(size, size, CV_8UC1, cv::Scalar(255));
  marker.copyTo(board(cv::Rect(quiet_px, quiet_px, marker_px, marker_px)));
  // Albedo under the scene light: paper is neither 0 nor 255.
  cv::Mat lut(1, 256, CV_8UC1);
  for (int i = 0; i < 256; ++i) {
    lut.at<std::uint8_t>(i) = cv::saturate_cast<std::uint8_t>(r.board_albedo_black +
                                                              (r.board_albedo_white - r.board_albedo_black) * i / 255.0);
  }
  cv::LUT(board, lut, board);
  return board;
}

// Outlines of the white data cells of a marker, as closed loops of cell corners (marker cell
// units, 0..6), with no edge between two white cells: filled in one anti-aliased pass, the
// regions show no seams where cells meet.
std::vector<std::vector<cv::Point>> white_cell_outlines(const MarkerConfig& m) {
  cv::Mat bits;
  cv::aruco::drawMarker(cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50), m.id, 6, bits, 1);
  auto white = [&](int x, int y) { return x >= 0 && y >= 0 && x < 6 && y < 6 && bits.at<std::uint8_t>(y, x) > 127; };
  // Directed boundary edges, white on the left when walking in image axes (y down): each white
  // cell's edges that face a non-white neighbour.
  std::multimap<std::pair<int, int>, std::pair<int, int>> edges;
  for (int y = 0; y < 6; ++y) {
    for (int x = 0; x < 6; ++x) {
      if (!white(x, y)) continue;
      if (!white(x, y - 1)) edges.insert({{x + 1, y}, {x, y}});
      if (!white(x - 1, y)) edges.insert({{x, y}, {x, y + 1}});
      if (!white(x, y + 1)) edges.insert({{x, y + 1}, {x + 1, y + 1}});
      if (!white(x + 1, y)) edges.insert({{x + 1, y + 1}, {x + 1, y}});
    }
  }
  std::vector<std::vector<cv::Point>> loops;
  while (!edges.empty()) {
    auto it = edges.begin();
    const auto start = it->first;
    std::vector<cv::Point> loop{cv::Point(start.first, start.second)};
    auto at = it->second;
    edges.erase(it);
    while (at != start) {
      loop.emplace_back(at.first, at.second);
      auto next = edges.find(at);
      if (next == edges.end()) break;  // cannot happen for cell outlines; stop rather than spin
      at = next->second;
      edges.erase(next);
    }
    loops.push_back(std::move(loop));
  }
  return loops;
}

// Room texture: 0.5 m floor tiles, wall stripes, a plain ceiling; low contrast, so that the
// board stays the strongest feature, but not a clean background.
double room_shade(int face, const Eigen::Vector3d& h) {
  auto tile = [](double a, double b, double size) {
    return ((static_cast<long>(std::floor(a / size)) + static_cast<long>(std::floor(b / size))) & 1L) != 0;
  };
  switch (face) {
    case 0:  // floor
      return (tile(h.x(), h.y(), 0.5) ? 95.0 : 125.0) + 10.0 * std::sin(1.3 * h.x() + 0.7 * h.y());
    case 1:  // ceiling
      return 200.0;
    default: {  // walls: vertical stripes with a dado line
      const double along = (face == 2 || face == 3) ? h.y() : h.x();
      const double base = tile(along, 0.0, 0.3) ? 150.0 : 170.0;
      return (h.z() > 0.9 && h.z() < 1.0) ? 110.0 : base;
    }
  }
}

}  // namespace

SceneRenderer::SceneRenderer(const WorldConfig& world, const CameraConfig& config, const PinholeCamera& camera)
    : world_(world), cfg_(config), camera_(camera) {
  mips_.push_back(make_board_texture(world.marker, config.render));
  quiet_px_ = (mips_.front().cols - 6 * config.render.texture_px_per_cell) / 2;
  white_outlines_ = white_cell_outlines(world.marker);
  while (mips_.back().cols > 24) {
    cv::Mat next;
    cv::resize(mips_.back(), next, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
    mips_.push_back(next);
  }
  frame_.create(camera.height(), camera.width(), CV_8UC1);
  const int bw = std::max(2, static_cast<int>(std::lround(camera.width() * config.render.background_scale)));
  const int bh = std::max(2, static_cast<int>(std::lround(camera.height() * config.render.background_scale)));
  room_small_.create(bh, bw, CV_8UC1);
  // One Gaussian tile (Box-Muller, fixed generator) for the life of the renderer, split into its
  // positive and negative parts so that applying it is two saturating SIMD adds; each frame reads
  // it at an offset drawn from the episode's generator, so the noise is a function of the seed.
  noise_pos_.create(2 * camera.height(), 2 * camera.width(), CV_8UC1);
  noise_neg_.create(noise_pos_.size(), CV_8UC1);
  noise_pos_.setTo(0);
  noise_neg_.setTo(0);
  const double sigma = config.render.noise_std;
  if (sigma > 0.0) {
    Rng tile_rng(0x6e6f697365ULL);
    for (int y = 0; y < noise_pos_.rows; ++y) {
      auto* pos = noise_pos_.ptr<std::uint8_t>(y);
      auto* neg = noise_neg_.ptr<std::uint8_t>(y);
      for (int x = 0; x < noise_pos_.cols; ++x) {
        const double u1 = std::max(tile_rng.uniform01(), 1e-300), u2 = tile_rng.uniform01();
        const long v = std::lround(sigma * std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2));
        pos[x] = static_cast<std::uint8_t>(std::clamp(v, 0L, 255L));
        neg[x] = static_cast<std::uint8_t>(std::clamp(-v, 0L, 255L));
      }
    }
  }
  gain_lut_.create(1, 256, CV_8UC1);
  reset(0);
}

void SceneRenderer::reset(std::uint64_t camera_seed) { rng_ = Rng(camera_seed); }

const cv::Mat& SceneRenderer::render(const CameraPose& pose) {
  // Per-frame sensor draws first, so the random stream does not depend on what is in view.
  gain_ = 1.0 + cfg_.render.exposure_jitter * (2.0 * rng_.uniform01() - 1.0);
  noise_offset_ = cv::Point(static_cast<int>(rng_() % static_cast<std::uint64_t>(camera_.width())),
                            static_cast<int>(rng_() % static_cast<std::uint64_t>(camera_.height())));
  board_.reset();
  // Board placement decides whether the room is visible at all.
  std::array<cv::Point2d, 4> corners{};
  bool in_front = true;
  const auto board_W = board_corners_W(world_.marker);
  for (int i = 0; i < 4; ++i) {
    const auto p = camera_.project(pose, board_W[static_cast<std::size_t>(i)]);
    if (!p) {
      in_front = false;  // a corner behind the camera: the board is beside or behind us; not drawn
      break;
    }
    corners[static_cast<std::size_t>(i)] = cv::Point2d(p->x(), p->y());
  }
  bool covers_frame = false;
  if (in_front) {
    std::vector<cv::Point2f> quad(corners.begin(), corners.end());
    covers_frame = true;
    for (const cv::Point2f c : {cv::Point2f(-1, -1), cv::Point2f(static_cast<float>(camera_.width()), -1),
                                cv::Point2f(-1, static_cast<float>(camera_.height())),
                                cv::Point2f(static_cast<float>(camera_.width()), static_cast<float>(camera_.height()))}) {
      covers_frame = covers_frame && cv::pointPolygonTest(quad, c, false) > 0;
    }
    double min_x = 1e18, min_y = 1e18, max_x = -1e18, max_y = -1e18;
    for (const auto& c : corners) {
      min_x = std::min(min_x, c.x);
      min_y = std::min(min_y, c.y);
      max_x = std::max(max_x, c.x);
      max_y = std::max(max_y, c.y);
    }
    const cv::Rect box = cv::Rect(cv::Point(static_cast<int>(std::floor(min_x)) - 1, static_cast<int>(std::floor(min_y)) - 1),
                                  cv::Point(static_cast<int>(std::ceil(max_x)) + 2, static_cast<int>(std::ceil(max_y)) + 2)) &
                         cv::Rect(0, 0, camera_.width(), camera_.height());
    if (!box.empty()) board_ = BoardProjection{corners, box, 0, 1};
  }
  if (!covers_frame) render_room(pose);
  if (board_) render_board();
  apply_sensor_effects();
  return frame_;
}

void SceneRenderer::render_room(const CameraPose& pose) {
  // The room is the world bounds grown by 0.3 m; each low-resolution pixel's ray exits it
  // through exactly one face.
  const Eigen::Vector3d lo = world_.bounds.min_W - Eigen::Vector3d::Constant(0.3);
  const Eigen::Vector3d hi = world_.bounds.max_W + Eigen::Vector3d::Constant(0.3);
  const Eigen::Vector3d floor_lo(lo.x(), lo.y(), 0.0);
  const Eigen::Vector3d& o = pose.p_WC;
  const double sx = static_cast<double>(camera_.width()) / room_small_.cols;
  const double sy = static_cast<double>(camera_.height()) / room_small_.rows;
  for (int j = 0; j < room_small_.rows; ++j) {
    auto* row = room_small_.ptr<std::uint8_t>(j);
    const double v = (j + 0.5) * sy - 0.5;
    for (int i = 0; i < room_small_.cols; ++i) {
      const double u = (i + 0.5) * sx - 0.5;
      const Eigen::Vector3d d = camera_.ray_W(pose, u, v);
      double t_exit = 1e18;
      int face = 1;
      // x walls (faces 4, 5), y walls (2, 3), floor (0) and ceiling (1).
      if (d.x() > 1e-12) { const double t = (hi.x() - o.x()) / d.x(); if (t < t_exit) { t_exit = t; face = 4; } }
      if (d.x() < -1e-12) { const double t = (lo.x() - o.x()) / d.x(); if (t < t_exit) { t_exit = t; face = 5; } }
      if (d.y() > 1e-12) { const double t = (hi.y() - o.y()) / d.y(); if (t < t_exit) { t_exit = t; face = 2; } }
      if (d.y() < -1e-12) { const double t = (lo.y() - o.y()) / d.y(); if (t < t_exit) { t_exit = t; face = 3; } }
      if (d.z() < -1e-12) { const double t = (floor_lo.z() - o.z()) / d.z(); if (t < t_exit) { t_exit = t; face = 0; } }
      if (d.z() > 1e-12) { const double t = (hi.z() - o.z()) / d.z(); if (t < t_exit) { t_exit = t; face = 1; } }
      const Eigen::Vector3d h = o + std::max(t_exit, 0.0) * d;
      row[i] = cv::saturate_cast<std::uint8_t>(room_shade(face, h));
    }
  }
  cv::resize(room_small_, frame_, frame_.size(), 0, 0, cv::INTER_LINEAR);
}

void SceneRenderer::render_board() {
  BoardProjection& b = *board_;
  const MarkerConfig& m = world_.marker;
  // Marker cell size in pixels, from the board's mean projected edge length (9 cells for the
  // default quiet zone; the ratio is exact for any).
  double edge_px = 0.0;
  for (int i = 0; i < 4; ++i) edge_px += cv::norm(b.corners[static_cast<std::size_t>(i)] - b.corners[static_cast<std::size_t>((i + 1) % 4)]);
  edge_px /= 4.0;
  const double cell_px = edge_px * (m.side_m / 6.0) / m.board_side_m();
  b.supersample = cell_px < cfg_.render.supersample_below_cell_px ? 2 : 1;
  // Mip level whose texel is just below one output sample: no aliasing, no extra blur.
  const double texels_per_sample = mips_.front().cols / (edge_px * b.supersample);
  b.mip_level = std::clamp(static_cast<int>(std::floor(std::log2(std::max(texels_per_sample, 1.0)))), 0,
                           static_cast<int>(mips_.size()) - 1);
  const cv::Mat& tex = mips_[static_cast<std::size_t>(b.mip_level)];
  // Texel centres are at integers, so the texture's outer edges are at -0.5 and size - 0.5.
  const float n = static_cast<float>(tex.cols) - 0.5F;
  const std::array<cv::Point2f, 4> src{cv::Point2f(-0.5F, -0.5F), cv::Point2f(n, -0.5F), cv::Point2f(n, n),
                                       cv::Point2f(-0.5F, n)};
  std::array<cv::Point2f, 4> dst{};
  for (int i = 0; i < 4; ++i) dst[static_cast<std::size_t>(i)] = b.corners[static_cast<std::size_t>(i)];
  const cv::Matx33d image_to_tex(cv::getPerspectiveTransform(dst.data(), src.data()));
  // The plain white board first, as an exact anti-aliased quad: it shows through the half texel
  // at the texture's rim that bilinear sampling leaves transparent, and lets a large board warp
  // only its marker.
  constexpr int kShift = 4;
  std::array<cv::Point, 4> quad{};
  for (std::size_t i = 0; i < 4; ++i) {
    quad[i] = cv::Point(static_cast<int>(std::lround(b.corners[i].x * (1 << kShift))),
                        static_cast<int>(std::lround(b.corners[i].y * (1 << kShift))));
  }
  cv::fillConvexPoly(frame_, quad.data(), 4, cv::Scalar(cfg_.render.board_albedo_white), cv::LINE_AA, kShift);
  const int k = b.supersample;
  if (k == 1) {
    // A large board is piecewise constant: exact anti-aliased polygons, whatever its size, cost
    // about what its outline does (a full-frame warp cost ~1 ms). Cell corners map through the
    // texture's homography; texel edges lie at -0.5 of texel centres.
    const cv::Matx33d tex_to_image = image_to_tex.inv();
    const double texels_per_cell = static_cast<double>(cfg_.render.texture_px_per_cell) * tex.cols / mips_.front().cols;
    const double origin = quiet_px_ * static_cast<double>(tex.cols) / mips_.front().cols - 0.5;
    auto to_image = [&](double cx, double cy) {
      const cv::Vec3d p = tex_to_image * cv::Vec3d(origin + cx * texels_per_cell, origin + cy * texels_per_cell, 1.0);
      return cv::Point(static_cast<int>(std::lround(p[0] / p[2] * (1 << kShift))),
                       static_cast<int>(std::lround(p[1] / p[2] * (1 << kShift))));
    };
    const std::array<cv::Point, 4> square{to_image(0, 0), to_image(6, 0), to_image(6, 6), to_image(0, 6)};
    cv::fillConvexPoly(frame_, square.data(), 4, cv::Scalar(cfg_.render.board_albedo_black), cv::LINE_AA, kShift);
    outline_px_.resize(white_outlines_.size());
    for (std::size_t i = 0; i < white_outlines_.size(); ++i) {
      outline_px_[i].clear();
      for (const cv::Point& c : white_outlines_[i]) outline_px_[i].push_back(to_image(c.x, c.y));
    }
    cv::fillPoly(frame_, outline_px_, cv::Scalar(cfg_.render.board_albedo_white), cv::LINE_AA, kShift);
    return;
  }
  // A small board: 2x2 supersampled warp of the minified texture inside its box, then averaged.
  const cv::Rect box = b.box;
  const double c = 0.5 / k - 0.5;  // output sample (xs, ys) sits at image (box.x + (xs + 0.5)/k - 0.5, ...)
  const cv::Matx33d sample_to_image(1.0 / k, 0, box.x + c, 0, 1.0 / k, box.y + c, 0, 0, 1);
  const cv::Matx33d sample_to_tex = image_to_tex * sample_to_image;
  cv::Mat roi = frame_(box);
  cv::resize(roi, supersampled_, cv::Size(roi.cols * k, roi.rows * k), 0, 0, cv::INTER_NEAREST);
  cv::warpPerspective(tex, supersampled_, sample_to_tex, supersampled_.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                      cv::BORDER_TRANSPARENT);
  cv::resize(supersampled_, roi, roi.size(), 0, 0, cv::INTER_AREA);
}

void SceneRenderer::apply_sensor_effects() {
  if (cfg_.render.exposure_jitter > 0.0) {
    auto* lut = gain_lut_.ptr<std::uint8_t>();
    for (int i = 0; i < 256; ++i) lut[i] = cv::saturate_cast<std::uint8_t>(i * gain_);
    cv::LUT(frame_, gain_lut_, frame_);
  }
  if (cfg_.render.noise_std > 0.0) {
    const cv::Rect window(noise_offset_, frame_.size());
    cv::add(frame_, noise_pos_(window), frame_);
    cv::subtract(frame_, noise_neg_(window), frame_);
  }
}

}  // namespace spikeservo::camera
