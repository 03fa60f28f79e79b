// spikeservo._core: the Python binding of the environment core (spikeservo/env), the expert and
// snn_inference's core. Only conversion lives here: numpy and dicts in, domain types to the cores,
// numpy and dicts out. The Gymnasium-facing classes are in spikeservo/__init__.py.

#include "spikeservo/common/config.hpp"
#include "spikeservo/common/paths.hpp"
#include "spikeservo/env/policy_evaluation.hpp"
#include "spikeservo/env/servo_env.hpp"
#include "spikeservo/env/vector_servo_env.hpp"
#include "spikeservo/evaluator/eval_metrics.hpp"
#include "spikeservo/expert/pid_expert.hpp"
#include "spikeservo/snn_inference/snn_inference.hpp"

#include <fmt/format.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

namespace py = pybind11;

namespace spikeservo::python {
namespace {

using env::EnvSetup;
using env::EnvStep;

std::shared_ptr<const EnvSetup> load_setup(const std::optional<std::filesystem::path>& dir, bool camera,
                                           const std::vector<std::string>& sets, bool camera_in_loop) {
  return std::make_shared<const EnvSetup>(EnvSetup::load(dir ? *dir : config_dir(), sets, camera, camera_in_loop));
}

// One call at a time per object: a second thread calling while the first runs without the GIL
// (or close() under it) would race on the environment. Held for the call; the object stays alive
// through the shared_ptr taken with it.
template <class T>
class InUse {
 public:
  InUse(const std::shared_ptr<T>& object, std::atomic<bool>& busy, const char* what) : object_(object), busy_(busy) {
    if (!object_) throw py::value_error(fmt::format("the {} is closed", what));
    if (busy_.exchange(true)) throw py::value_error(fmt::format("the {} is in use by another thread", what));
  }
  ~InUse() { busy_ = false; }
  InUse(const InUse&) = delete;
  InUse& operator=(const InUse&) = delete;
  T& operator*() const { return *object_; }
  T* operator->() const { return object_.get(); }

 private:
  std::shared_ptr<T> object_;
  std::atomic<bool>& busy_;
};

py::array_t<double> vec(const Eigen::Vector3d& v) {
  py::array_t<double> a(3);
  std::memcpy(a.mutable_data(), v.data(), 3 * sizeof(double));
  return a;
}

std::string outcome_text(const EnvStep& s) {
  return s.outcome == EpisodeOutcome::None ? std::string("running") : std::string(to_string(s.outcome));
}

py::dict info_of(const EnvStep& s) {
  const VehicleState& st = s.state;
  py::dict d;
  d["p_W"] = vec(st.body.p_W);
  d["v_W"] = vec(st.body.v_W);
  py::array_t<double> q(4);
  auto* qd = q.mutable_data();
  qd[0] = st.body.q_WB.w(), qd[1] = st.body.q_WB.x(), qd[2] = st.body.q_WB.y(), qd[3] = st.body.q_WB.z();
  d["q_WB"] = q;
  d["omega_B"] = vec(st.body.omega_B);
  d["sim_time_s"] = st.sim_time_s;
  d["step"] = st.step;
  d["episode_id"] = st.episode_id;
  d["seed"] = s.seed;
  d["expert_action"] = vec(s.expert_v_W);
  d["marker_visible"] = s.marker_visible;
  d["outcome"] = outcome_text(s);
  d["active_source"] = std::string(to_string(st.active_source));
  d["applied_v_W"] = vec(st.applied_v_W);
  d["watchdog"] = st.watchdog_active;
  d["crashed"] = st.crashed;
  d["out_of_bounds"] = st.out_of_bounds;
  return d;
}

py::array_t<float> obs_of(const EnvStep& s, std::size_t dim) {
  py::array_t<float> a(static_cast<py::ssize_t>(dim));
  std::memcpy(a.mutable_data(), s.obs.data(), dim * sizeof(float));
  return a;
}

// A real-valued array of `shape` as float64 (a copy only when the dtype or layout differs).
// TypeError for a non-numeric one, ValueError for a wrong shape or a non-finite value.
py::array_t<double, py::array::c_style> actions_from(const py::handle& obj, const char* name,
                                                    std::vector<py::ssize_t> shape) {
  py::array a = py::array::ensure(obj);
  if (!a) throw py::type_error(fmt::format("{} must be an array of numbers, got {}", name, std::string(py::str(obj.get_type()))));
  const char kind = a.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u') {
    throw py::type_error(fmt::format("{} must hold real numbers, got dtype {}", name, std::string(py::str(a.dtype()))));
  }
  auto d = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
  bool ok = d.ndim() == static_cast<py::ssize_t>(shape.size());
  for (std::size_t i = 0; ok && i < shape.size(); ++i) ok = d.shape(static_cast<py::ssize_t>(i)) == shape[i];
  if (!ok) {
    std::string got, want;
    for (py::ssize_t i = 0; i < d.ndim(); ++i) got += (i ? ", " : "") + std::to_string(d.shape(i));
    for (std::size_t i = 0; i < shape.size(); ++i) want += (i ? ", " : "") + std::to_string(shape[i]);
    throw py::value_error(fmt::format("{} must have shape ({}{}), got ({}{})", name, want, shape.size() == 1 ? "," : "",
                                      got, d.ndim() == 1 ? "," : ""));
  }
  const double* p = d.data();
  for (py::ssize_t i = 0; i < d.size(); ++i) {
    if (!std::isfinite(p[i])) throw py::value_error(fmt::format("{} holds a non-finite value ({})", name, p[i]));
  }
  return d;
}

class Env {
 public:
  Env(std::shared_ptr<const EnvSetup> setup, std::optional<std::uint64_t> seed)
      : setup_(std::move(setup)), env_(std::make_shared<env::ServoEnv>(*setup_, seed)) {}

  py::tuple reset(std::optional<std::uint64_t> seed, std::optional<std::vector<double>> pose) {
    std::optional<Eigen::Vector3d> p0;
    if (pose) {
      if (pose->size() != 3) throw py::value_error("options['pose'] must be three numbers: x, y, z [m]");
      p0 = Eigen::Vector3d((*pose)[0], (*pose)[1], (*pose)[2]);
    }
    InUse e(env_, busy_, "environment");
    const EnvStep* s = nullptr;
    {
      py::gil_scoped_release nogil;
      s = &e->reset(seed, p0);
    }
    return py::make_tuple(obs_of(*s, setup_->obs_dim()), info_of(*s));
  }

  py::tuple step(const py::handle& action) {
    auto a = actions_from(action, "action", {3});
    InUse e(env_, busy_, "environment");
    const Eigen::Vector3d v(a.data()[0], a.data()[1], a.data()[2]);
    const EnvStep* s = nullptr;
    {
      py::gil_scoped_release nogil;
      s = &e->step(v);
    }
    return py::make_tuple(obs_of(*s, setup_->obs_dim()), s->reward, s->terminated, s->truncated, info_of(*s));
  }

  py::array_t<std::uint8_t> render() {
    InUse e(env_, busy_, "environment");
    cv::Mat rgb = e->render();
    py::array_t<std::uint8_t> a({rgb.rows, rgb.cols, 3});
    for (int r = 0; r < rgb.rows; ++r) std::memcpy(a.mutable_data(r, 0, 0), rgb.ptr(r), static_cast<std::size_t>(rgb.cols) * 3);
    return a;
  }

  void close() {
    if (busy_) throw py::value_error("the environment is in use by another thread");
    env_.reset();
  }
  [[nodiscard]] bool closed() const { return !env_; }

 private:
  std::shared_ptr<const EnvSetup> setup_;
  std::shared_ptr<env::ServoEnv> env_;
  std::atomic<bool> busy_{false};
};

class VectorEnv {
 public:
  VectorEnv(std::shared_ptr<const EnvSetup> setup, std::size_t n, std::size_t threads, std::optional<std::uint64_t> seed,
            const std::string& mode)
      : setup_(std::move(setup)) {
    const auto m = env::parse_autoreset_mode(mode);
    if (!m) throw py::value_error(fmt::format("autoreset_mode must be 'next_step', 'same_step' or 'disabled', not '{}'", mode));
    if (n == 0) throw py::value_error("num_envs must be >= 1");
    v_ = std::make_shared<env::VectorServoEnv>(*setup_, n, threads, seed, *m);
  }

  py::tuple reset(std::optional<std::uint64_t> seed, const py::object& mask) {
    InUse v(v_, busy_, "vector environment");
    std::vector<std::uint8_t> m;
    if (!mask.is_none()) {
      py::array a = py::array::ensure(mask);
      if (!a || a.dtype().kind() != 'b') throw py::type_error("options['reset_mask'] must be an array of bools");
      auto b = py::array_t<bool, py::array::c_style | py::array::forcecast>::ensure(a);
      if (b.ndim() != 1 || b.shape(0) != static_cast<py::ssize_t>(v->size())) {
        throw py::value_error(fmt::format("options['reset_mask'] must have shape ({},)", v->size()));
      }
      for (py::ssize_t i = 0; i < b.shape(0); ++i) m.push_back(b.data()[i] ? 1 : 0);
    }
    {
      py::gil_scoped_release nogil;
      v->reset(seed, m);
    }
    return py::make_tuple(batch_obs(*v), batch_info(*v));
  }

  py::tuple step(const py::handle& actions) {
    InUse v(v_, busy_, "vector environment");
    const auto n = static_cast<py::ssize_t>(v->size());
    auto a = actions_from(actions, "actions", {n, 3});
    {
      py::gil_scoped_release nogil;
      v->step({a.data(), static_cast<std::size_t>(3 * n)});
    }
    py::array_t<double> reward(n);
    py::array_t<bool> terminated(n), truncated(n);
    for (py::ssize_t i = 0; i < n; ++i) {
      const EnvStep& s = v->at(static_cast<std::size_t>(i));
      reward.mutable_data()[i] = s.reward;
      terminated.mutable_data()[i] = s.terminated;
      truncated.mutable_data()[i] = s.truncated;
    }
    return py::make_tuple(batch_obs(*v), reward, terminated, truncated, batch_info(*v));
  }

  void close() {
    if (busy_) throw py::value_error("the vector environment is in use by another thread");
    v_.reset();
  }
  [[nodiscard]] bool closed() const { return !v_; }
  [[nodiscard]] std::size_t size() { return InUse(v_, busy_, "vector environment")->size(); }
  [[nodiscard]] std::size_t threads() { return InUse(v_, busy_, "vector environment")->threads(); }

  // For evaluate_policy, which holds it for the whole evaluation.
  [[nodiscard]] InUse<env::VectorServoEnv> use() { return {v_, busy_, "vector environment"}; }

 private:
  py::array_t<float> batch_obs(const env::VectorServoEnv& v) const {
    const auto n = static_cast<py::ssize_t>(v.size()), d = static_cast<py::ssize_t>(setup_->obs_dim());
    py::array_t<float> obs({n, d});
    for (py::ssize_t i = 0; i < n; ++i) {
      std::memcpy(obs.mutable_data(i, 0), v.at(static_cast<std::size_t>(i)).obs.data(), static_cast<std::size_t>(d) * sizeof(float));
    }
    return obs;
  }

  // The info of every environment's step `of(i)`, as arrays with a leading dimension n.
  template <class Of>
  py::dict infos(std::size_t n_envs, Of of) const {
    const auto n = static_cast<py::ssize_t>(n_envs);
    py::array_t<double> p({n, py::ssize_t{3}}), vel({n, py::ssize_t{3}}), q({n, py::ssize_t{4}}),
        omega({n, py::ssize_t{3}}), expert({n, py::ssize_t{3}}), applied({n, py::ssize_t{3}});
    py::array_t<double> t(n);
    py::array_t<std::uint32_t> step(n), episode(n);
    py::array_t<std::uint64_t> seed(n);
    py::array_t<bool> visible(n), crashed(n), oob(n), watchdog(n);
    py::list outcome, active;
    auto put3 = [](py::array_t<double>& a, py::ssize_t i, const Eigen::Vector3d& x) {
      std::memcpy(a.mutable_data(i, 0), x.data(), 3 * sizeof(double));
    };
    for (py::ssize_t i = 0; i < n; ++i) {
      const EnvStep& s = of(static_cast<std::size_t>(i));
      const BodyState& b = s.state.body;
      put3(p, i, b.p_W);
      put3(vel, i, b.v_W);
      put3(omega, i, b.omega_B);
      put3(expert, i, s.expert_v_W);
      put3(applied, i, s.state.applied_v_W);
      double* qi = q.mutable_data(i, 0);
      qi[0] = b.q_WB.w(), qi[1] = b.q_WB.x(), qi[2] = b.q_WB.y(), qi[3] = b.q_WB.z();
      t.mutable_data()[i] = s.state.sim_time_s;
      step.mutable_data()[i] = s.state.step;
      episode.mutable_data()[i] = s.state.episode_id;
      seed.mutable_data()[i] = s.seed;
      visible.mutable_data()[i] = s.marker_visible;
      crashed.mutable_data()[i] = s.state.crashed;
      oob.mutable_data()[i] = s.state.out_of_bounds;
      watchdog.mutable_data()[i] = s.state.watchdog_active;
      outcome.append(outcome_text(s));
      active.append(std::string(to_string(s.state.active_source)));
    }
    py::dict info;
    info["p_W"] = p;
    info["v_W"] = vel;
    info["q_WB"] = q;
    info["omega_B"] = omega;
    info["sim_time_s"] = t;
    info["step"] = step;
    info["episode_id"] = episode;
    info["seed"] = seed;
    info["expert_action"] = expert;
    info["marker_visible"] = visible;
    info["outcome"] = outcome;
    info["active_source"] = active;
    info["applied_v_W"] = applied;
    info["watchdog"] = watchdog;
    info["crashed"] = crashed;
    info["out_of_bounds"] = oob;
    return info;
  }

  py::dict batch_info(const env::VectorServoEnv& v) const {
    py::dict info = infos(v.size(), [&](std::size_t i) -> const EnvStep& { return v.at(i); });
    if (v.mode() == env::AutoresetMode::SameStep) {
      // Gymnasium's SAME_STEP: the ended episodes' last observation and info, where the mask says so.
      const auto n = static_cast<py::ssize_t>(v.size()), d = static_cast<py::ssize_t>(setup_->obs_dim());
      py::array_t<float> final_obs({n, d});
      py::array_t<bool> has_final(n);
      for (py::ssize_t i = 0; i < n; ++i) {
        const auto& fin = v.final_step(static_cast<std::size_t>(i));
        has_final.mutable_data()[i] = fin.has_value();
        std::memcpy(final_obs.mutable_data(i, 0), (fin ? *fin : v.at(static_cast<std::size_t>(i))).obs.data(),
                    static_cast<std::size_t>(d) * sizeof(float));
      }
      info["final_obs"] = final_obs;
      info["_final_obs"] = has_final;
      info["final_info"] = infos(v.size(), [&](std::size_t i) -> const EnvStep& {
        const auto& fin = v.final_step(i);
        return fin ? *fin : v.at(i);
      });
      info["_final_info"] = has_final;
    }
    return info;
  }

  std::shared_ptr<const EnvSetup> setup_;
  std::shared_ptr<env::VectorServoEnv> v_;
  std::atomic<bool> busy_{false};
};

// The expert's command for a state given as the environments' info (p_W, v_W, sim_time_s, step,
// episode_id): a new episode id or step 0 clears its integrator, as in the expert service.
class Expert {
 public:
  explicit Expert(std::shared_ptr<const EnvSetup> setup)
      : setup_(std::move(setup)), expert_(setup_->services.expert, setup_->world.task.target_W) {}

  py::array_t<double> command(const py::dict& info) {
    VehicleState s;
    for (const char* k : {"p_W", "v_W", "sim_time_s", "step", "episode_id"}) {
      if (!info.contains(k)) throw py::value_error(fmt::format("state: missing key '{}'", k));
    }
    s.body.p_W = vec3_from(info["p_W"], "state['p_W']");
    s.body.v_W = vec3_from(info["v_W"], "state['v_W']");
    s.sim_time_s = scalar<double>(info["sim_time_s"], "state['sim_time_s']");
    s.step = scalar<std::uint32_t>(info["step"], "state['step']");
    s.episode_id = scalar<std::uint32_t>(info["episode_id"], "state['episode_id']");
    return vec(expert_.command(s).v_W);
  }
  void reset() { expert_.reset(); }

 private:
  template <class T>
  static T scalar(const py::handle& h, const char* name) {
    try {
      return h.cast<T>();
    } catch (const py::cast_error&) {
      throw py::type_error(fmt::format("{} must be a {}, got {}", name, std::is_integral_v<T> ? "non-negative int" : "number",
                                       std::string(py::str(h.get_type()))));
    }
  }
  static Eigen::Vector3d vec3_from(const py::handle& h, const char* name) {
    auto a = actions_from(h, name, {3});
    return {a.data()[0], a.data()[1], a.data()[2]};
  }
  std::shared_ptr<const EnvSetup> setup_;
  expert::PidExpert expert_;
};

// A weights file flown exactly as snn_inference flies it (its core, SnnInference): reset() begins
// an episode (the LIF state cleared), step(obs) answers the next Features sample.
class SnnPolicy {
 public:
  SnnPolicy(std::shared_ptr<const EnvSetup> setup, const std::filesystem::path& weights)
      : setup_(std::move(setup)), inference_(setup_->services.inference) {
    inference_.load_file(weights);  // config::ConfigError: the file and its first problem
    reset();
  }

  void reset() {
    ++episode_;
    step_ = 0;
  }

  py::tuple step(const py::handle& obs) {
    auto a = actions_from(obs, "obs", {6});
    FeatureVector f;
    f.episode_id = episode_;
    f.step = step_++;
    for (std::size_t i = 0; i < 6; ++i) f.o[i] = static_cast<float>(a.data()[i]);
    f.visible = f.o[0] > 0.0F;
    const auto answer = inference_.step(f);
    if (!answer) throw py::value_error("snn_inference has no weights to fly");
    py::array_t<double> cmd = vec(answer->command.v_W);
    return py::make_tuple(cmd, answer->telemetry.spike_count, answer->telemetry.mean_rate);
  }

 private:
  std::shared_ptr<const EnvSetup> setup_;
  snn_inference::SnnInference inference_;
  std::uint32_t episode_ = 0;
  std::uint32_t step_ = 0;
};

std::string evaluate_policy(VectorEnv& fleet, std::uint32_t poses, std::uint64_t seed, std::uint32_t steps,
                            const py::function& act, const py::object& run_started, std::size_t obs_dim) {
  env::PolicyCallbacks cb;
  // act(ids, obs) returns (actions (k, 3), rates (k,) with NaN where none, spike counts (k,)).
  cb.act = [&](std::span<const std::size_t> envs, std::span<const float> obs, std::span<double> actions,
               std::span<env::PolicyTelemetry> telemetry) {
    py::gil_scoped_acquire gil;
    const auto k = static_cast<py::ssize_t>(envs.size());
    py::array_t<float> o({k, static_cast<py::ssize_t>(obs_dim)});
    std::memcpy(o.mutable_data(), obs.data(), obs.size() * sizeof(float));
    py::list ids;
    for (std::size_t e : envs) ids.append(e);
    const py::tuple r = act(ids, o);
    auto a = actions_from(r[0], "the policy's actions", {k, 3});
    std::memcpy(actions.data(), a.data(), actions.size() * sizeof(double));
    const auto rates = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(r[1]);
    const auto spikes = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(r[2]);
    for (py::ssize_t i = 0; i < k; ++i) {
      telemetry[static_cast<std::size_t>(i)].mean_rate = static_cast<float>(rates.data()[i]);
      telemetry[static_cast<std::size_t>(i)].spike_count = static_cast<std::uint32_t>(spikes.data()[i]);
    }
  };
  if (!run_started.is_none()) {
    cb.run_started = [&](std::size_t e) {
      py::gil_scoped_acquire gil;
      run_started(e);
    };
  }
  nlohmann::json summary;
  auto v = fleet.use();
  {
    py::gil_scoped_release nogil;
    summary = env::evaluate_policy(*v, {poses, seed, steps}, cb);
  }
  return summary.dump();
}

}  // namespace
}  // namespace spikeservo::python

PYBIND11_MODULE(_core, m) {
  using namespace spikeservo::python;
  namespace sp = spikeservo;
  m.doc() = "spikeservo's closed loop (physics, camera, expert, SNN) without DDS; see the spikeservo package";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const sp::config::ConfigError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const sp::env::EnvStateError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });

  py::class_<EnvSetup, std::shared_ptr<EnvSetup>>(m, "Setup")
      .def_property_readonly("obs_dim", &EnvSetup::obs_dim)
      .def_property_readonly("action_high", [](const EnvSetup& s) { return vec(s.env.action_v_max_mps); })
      .def_property_readonly("steps", [](const EnvSetup& s) { return s.env.steps; })
      .def_property_readonly("target_W", [](const EnvSetup& s) { return vec(s.world.task.target_W); })
      .def_property_readonly("camera", [](const EnvSetup& s) { return s.camera; })
      .def_property_readonly("image_shape", [](const EnvSetup& s) {
        return py::make_tuple(s.services.camera.intrinsics.height_px, s.services.camera.intrinsics.width_px, 3);
      });
  m.def("load_setup", &load_setup, py::arg("config_dir"), py::arg("camera"), py::arg("set"),
        py::arg("camera_in_loop"));

  py::class_<Env>(m, "Env")
      .def(py::init<std::shared_ptr<const EnvSetup>, std::optional<std::uint64_t>>(), py::arg("setup"), py::arg("seed"))
      .def("reset", &Env::reset, py::arg("seed"), py::arg("pose"))
      .def("step", &Env::step, py::arg("action"))
      .def("render", &Env::render)
      .def("close", &Env::close)
      .def_property_readonly("closed", &Env::closed);

  py::class_<VectorEnv>(m, "VectorEnv")
      .def(py::init<std::shared_ptr<const EnvSetup>, std::size_t, std::size_t, std::optional<std::uint64_t>,
                    const std::string&>(),
           py::arg("setup"), py::arg("n"), py::arg("threads"), py::arg("seed"), py::arg("autoreset_mode"))
      .def("reset", &VectorEnv::reset, py::arg("seed"), py::arg("mask"))
      .def("step", &VectorEnv::step, py::arg("actions"))
      .def("close", &VectorEnv::close)
      .def_property_readonly("closed", &VectorEnv::closed)
      .def_property_readonly("num_envs", &VectorEnv::size)
      .def_property_readonly("threads", &VectorEnv::threads);

  py::class_<Expert>(m, "Expert")
      .def(py::init<std::shared_ptr<const EnvSetup>>(), py::arg("setup"))
      .def("command", &Expert::command, py::arg("state"))
      .def("reset", &Expert::reset);

  py::class_<SnnPolicy>(m, "SnnPolicy")
      .def(py::init<std::shared_ptr<const EnvSetup>, const std::filesystem::path&>(), py::arg("setup"), py::arg("weights"))
      .def("reset", &SnnPolicy::reset)
      .def("step", &SnnPolicy::step, py::arg("obs"));

  m.def("evaluate_policy", &evaluate_policy, py::arg("fleet"), py::arg("poses"), py::arg("seed"), py::arg("steps"),
        py::arg("act"), py::arg("run_started"), py::arg("obs_dim"));
  m.def("summary_markdown", [](const std::string& summary) {
    return sp::evaluator::summary_markdown(nlohmann::json::parse(summary));
  });
}
