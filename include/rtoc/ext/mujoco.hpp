#pragma once
/// \file
/// \brief Optional MuJoCo adapter: a MuJoCo model as a plant for rtoc controllers.
///
/// Needs MuJoCo (tested with 2.2.2, Debian's libmujoco-dev) and the CMake target
/// `rtoc::mujoco` (cmake/rtocMujoco.cmake). Header-only, namespace `rtoc::ext`.
///
/// - `MujocoSim` owns one `mjModel` / `mjData` pair (RAII, movable, not copyable) and
///   steps it with a zero-order hold: `step(ctrl, period)` writes `ctrl` into `d->ctrl`
///   and runs `round(period / timestep)` calls of `mj_step`.
/// - `CartPoleMap<S>` and `QuadrotorMap<S>` translate between rtoc's model states and
///   inputs (models/cartpole.hpp, models/quadrotor.hpp) and MuJoCo's `qpos`, `qvel` and
///   `ctrl`. The conventions (frames, signs) are those of examples/cartpole/cartpole.xml
///   and examples/quadrotor/quadrotor.xml; docs/ext_mujoco.md derives them.
///
/// Status of each call (rtoc::Status, see docs/conventions.md):
/// - `Success`: done.
/// - `InvalidInput`: bad data (unreadable or malformed MJCF, unknown body/joint/actuator
///   name, NaN/Inf, wrong size, a period that is not a positive multiple of the
///   timestep, mass <= 0). Nothing was changed; `error()` says why.
/// - `NumericalFailure`: MuJoCo reported an instability during `step()` (warning
///   `mjWARN_BADQPOS`, `mjWARN_BADQVEL` or `mjWARN_BADQACC`: NaN, Inf or |value| > 1e10
///   in qpos, qvel or qacc) or qpos/qvel became non-finite. MuJoCo then resets `mjData`
///   to the model's initial state; `step()` instead restores the simulation state it had
///   before the call (time, qpos, qvel, act, warm start, ctrl, applied forces, mocap
///   poses, user data), runs `mj_forward` and keeps the message in `error()`.
///
/// MuJoCo's fatal errors: MuJoCo reports internal errors (out of `mjData` stack memory,
/// allocation failure in `mj_makeData`, API misuse) through `mju_user_error`, whose
/// default handler prints the message and calls `exit(1)`. This adapter installs no
/// handler of its own (the handlers are process-wide globals, shared with every other
/// MuJoCo user in the process); it avoids the documented misuse cases instead: names
/// are looked up with `mj_name2id` and checked, sizes are checked before every copy.
/// An application that must survive such errors installs its own `mju_user_error`
/// (one that does not return, e.g. `longjmp` or `abort`). MuJoCo's warnings go to
/// `mju_user_warning`; the default handler prints them and appends them to the file
/// MUJOCO_LOG.TXT in the working directory. `step()` detects the instability warnings
/// through `d->warning[...]` whatever handler is installed.
///
/// Real time: `step()`, `forward()`, `set_applied_force()` and the maps' `write`, `read`,
/// `write_input` allocate nothing (MuJoCo's `mj_step` works on the stack preallocated
/// in `mjData`; the rollback buffer is sized in `load()`). `load()` allocates.
/// Not thread-safe: use one `MujocoSim` per thread.

#include <mujoco/mujoco.h>

#include <Eigen/Core>
#include <cassert>
#include <cmath>
#include <cstdarg>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <utility>
#include <vector>

#include "rtoc/core/quaternion.hpp"
#include "rtoc/core/status.hpp"
#include "rtoc/core/types.hpp"
#include "rtoc/models/cartpole.hpp"
#include "rtoc/models/quadrotor.hpp"

namespace rtoc::ext {

namespace detail {

/// \cond RTOC_INTERNAL
// printf-format checking of detail::format_message and MujocoSim::fail; internal,
// #undef'd at the end of this header.
#if defined(__GNUC__) || defined(__clang__)
#define RTOC_MUJOCO_PRINTF(fmt_index, first_arg) __attribute__((format(printf, fmt_index, first_arg)))
#else
#define RTOC_MUJOCO_PRINTF(fmt_index, first_arg)
#endif
/// \endcond

/// printf into a fixed buffer (truncating, always terminated); no heap.
RTOC_MUJOCO_PRINTF(3, 4)
inline void format_message(char* buf, std::size_t size, const char* fmt, ...) noexcept {
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(buf, size, fmt, args);
  va_end(args);
}

/// Name for messages (never null).
inline const char* safe_name(const char* name) noexcept { return name != nullptr ? name : "(null)"; }

/// MuJoCo id of a named object, or -1 (also for a null name).
inline int lookup(const mjModel* m, mjtObj type, const char* name) noexcept {
  if (m == nullptr || name == nullptr) return -1;
  return mj_name2id(m, type, name);
}

/// The warnings that mean "the simulation became unstable" (MuJoCo then resets mjData).
inline constexpr int kInstabilityWarnings[3] = {mjWARN_BADQPOS, mjWARN_BADQVEL, mjWARN_BADQACC};

}  // namespace detail

template <typename S>
class CartPoleMap;
template <typename S>
class QuadrotorMap;

/// \brief One MuJoCo model and its data, stepped with a zero-order hold on `ctrl`.
///
/// \code
///   rtoc::ext::MujocoSim sim;
///   if (sim.load("examples/cartpole/cartpole.xml") != rtoc::Status::Success) puts(sim.error());
///   Eigen::VectorXd ctrl = Eigen::VectorXd::Zero(sim.nu());   // or a fixed-size vector
///   sim.step(ctrl, 0.01);   // 5 mj_step calls of 2 ms with d->ctrl = ctrl
/// \endcode
class MujocoSim {
 public:
  /// Capacity of the message buffer behind `error()` (longer messages are truncated).
  static constexpr std::size_t kErrorCapacity = 1024;
  /// Relative tolerance on `period = n * timestep` in `step()`.
  static constexpr double kPeriodTolerance = 1e-9;

  MujocoSim() noexcept { error_[0] = '\0'; }
  ~MujocoSim() { unload(); }
  MujocoSim(const MujocoSim&) = delete;
  MujocoSim& operator=(const MujocoSim&) = delete;
  /// \brief Take over `other`'s model, data, rollback buffer and `error()` message;
  /// `other` is left empty (not loaded, `error()` "").
  MujocoSim(MujocoSim&& other) noexcept { take(other); }
  /// \brief Free this simulation's model and data, then take over `other`'s as the move
  /// constructor does (self-assignment does nothing).
  MujocoSim& operator=(MujocoSim&& other) noexcept {
    if (this != &other) {
      unload();
      take(other);
    }
    return *this;
  }

  /// \brief Parse and compile an MJCF (or URDF) file, allocate its `mjData`, run `mj_forward`.
  /// \param[in] mjcf_path file name (null: InvalidInput)
  /// \return Success; InvalidInput when MuJoCo cannot read or compile the file (its
  ///         message is in `error()`) or the library's version differs from the
  ///         header's. On failure a previously loaded model is kept.
  Status load(const char* mjcf_path) {
    if (mjcf_path == nullptr) return fail(Status::InvalidInput, "load: null file name");
    if (mj_version() != mjVERSION_HEADER) {
      return fail(Status::InvalidInput, "load: MuJoCo library version %d does not match its header (%d)",
                  mj_version(), mjVERSION_HEADER);
    }
    char message[kErrorCapacity] = "";
    mjModel* m = mj_loadXML(mjcf_path, nullptr, message, static_cast<int>(sizeof message));
    if (m == nullptr) {
      // MuJoCo's messages span several lines; keep them on one.
      for (char* c = message; *c != '\0'; ++c)
        if (*c == '\n' || *c == '\r') *c = ' ';
      std::size_t len = std::strlen(message);
      while (len > 0 && message[len - 1] == ' ') message[--len] = '\0';
      return fail(Status::InvalidInput, "load '%s': %s", mjcf_path, len > 0 ? message : "MuJoCo gave no reason");
    }
    mjData* d = mj_makeData(m);
    if (d == nullptr) {
      mj_deleteModel(m);
      return fail(Status::InvalidInput, "load '%s': mj_makeData failed", mjcf_path);
    }
    unload();
    m_ = m;
    d_ = d;
    snapshot_.assign(snapshot_size(), mjtNum(0));
    mj_forward(m_, d_);
    return Status::Success;
  }

  /// \brief Free the model and data (loaded() is false afterwards).
  void unload() noexcept {
    if (d_ != nullptr) mj_deleteData(d_);
    if (m_ != nullptr) mj_deleteModel(m_);
    d_ = nullptr;
    m_ = nullptr;
  }

  /// True when a model and its `mjData` are loaded (a successful `load()`, no `unload()` since).
  bool loaded() const noexcept { return m_ != nullptr && d_ != nullptr; }
  /// \brief The owned `mjModel` (null when nothing is loaded); freed by `unload()`, a
  /// successful `load()` or the destructor.
  mjModel* model() noexcept { return m_; }
  /// The owned `mjModel`, read-only (null when nothing is loaded).
  const mjModel* model() const noexcept { return m_; }
  /// The owned `mjData` (null when nothing is loaded); freed with the model.
  mjData* data() noexcept { return d_; }
  /// The owned `mjData`, read-only (null when nothing is loaded).
  const mjData* data() const noexcept { return d_; }

  /// \brief Message of the most recent call that did not return Success ("" before any).
  const char* error() const noexcept { return error_; }

  /// Integration timestep `m->opt.timestep` [s] (0 when nothing is loaded).
  double timestep() const noexcept { return loaded() ? m_->opt.timestep : 0.0; }
  /// Simulation time `d->time` [s] (0 when nothing is loaded).
  double time() const noexcept { return loaded() ? d_->time : 0.0; }
  /// Number of position coordinates `m->nq`, the size of `qpos` (0 when nothing is loaded).
  int nq() const noexcept { return loaded() ? m_->nq : 0; }
  /// Number of degrees of freedom `m->nv`, the size of `qvel` (0 when nothing is loaded).
  int nv() const noexcept { return loaded() ? m_->nv : 0; }
  /// Number of actuators `m->nu`, the size of `ctrl` in `step()` (0 when nothing is loaded).
  int nu() const noexcept { return loaded() ? m_->nu : 0; }

  /// \brief Number of `mj_step` calls in `period`, or -1 when `period` is not finite, not
  /// positive or not a multiple of the timestep within `kPeriodTolerance` (relative).
  long steps_per_period(double period) const noexcept {
    if (!loaded() || !std::isfinite(period) || period <= 0.0) return -1;
    const double ts = m_->opt.timestep;
    const double ratio = period / ts;
    if (!std::isfinite(ratio) || ratio > 1e15) return -1;
    const long n = std::lround(ratio);
    if (n < 1 || std::abs(double(n) * ts - period) > kPeriodTolerance * period) return -1;
    return n;
  }

  /// \brief `mj_resetData` (qpos0, zero qvel, ctrl, applied forces, time) then `mj_forward`.
  Status reset() {
    if (!loaded()) return fail(Status::InvalidInput, "reset: no model loaded");
    mj_resetData(m_, d_);
    mj_forward(m_, d_);
    return Status::Success;
  }

  /// \brief `mj_forward`: positions, velocities and accelerations (`d->qacc`) of the
  /// current state; nothing is integrated. Allocation-free.
  Status forward() {
    if (!loaded()) return fail(Status::InvalidInput, "forward: no model loaded");
    mj_forward(m_, d_);
    return Status::Success;
  }

  /// \brief Set a body's mass, scaling its rotational inertia by the same factor (so
  /// its radii of gyration are kept), then recompute the model constants that depend
  /// on mass (`mj_setConst`: subtree masses, inverse weights, actuator acc0). The
  /// simulation state (time, qpos, qvel, act) is kept; `mj_forward` is run.
  /// \param[in] body MJCF body name (not the world)
  /// \param[in] mass new mass [kg], finite and > 0
  /// \return Success; InvalidInput for an unknown body, the world body, a massless
  ///         body (nothing to scale) or a bad mass (nothing changed then)
  Status set_body_mass(const char* body, double mass) {
    if (!loaded()) return fail(Status::InvalidInput, "set_body_mass: no model loaded");
    const int id = detail::lookup(m_, mjOBJ_BODY, body);
    if (id < 0) return fail(Status::InvalidInput, "body '%s' not found", detail::safe_name(body));
    if (id == 0) return fail(Status::InvalidInput, "set_body_mass: '%s' is the world body", body);
    if (!std::isfinite(mass) || mass <= 0.0)
      return fail(Status::InvalidInput, "set_body_mass: mass %g of body '%s' must be finite and > 0", mass, body);
    const mjtNum old = m_->body_mass[id];
    if (!(old > 0.0)) return fail(Status::InvalidInput, "set_body_mass: body '%s' has no mass to scale", body);
    const mjtNum factor = mass / old;
    m_->body_mass[id] = mass;
    for (int k = 0; k < 3; ++k) m_->body_inertia[3 * id + k] *= factor;
    // mj_setConst evaluates the model at qpos0 and leaves d->qpos there: keep the state.
    save_state();
    mj_setConst(m_, d_);
    restore_state();
    mj_forward(m_, d_);
    return Status::Success;
  }

  /// \brief Cartesian force (and torque) on a body, world frame, applied at the body's
  /// centre of mass (`d->xfrc_applied`). It persists over steps until changed, cleared
  /// by `clear_applied_forces()` or `reset()`. Allocation-free.
  /// \param[in] body         MJCF body name (not the world)
  /// \param[in] force_world  force [N], finite
  /// \param[in] torque_world torque [N m], finite (default zero)
  Status set_applied_force(const char* body, const Eigen::Vector3d& force_world,
                           const Eigen::Vector3d& torque_world = Eigen::Vector3d::Zero()) {
    if (!loaded()) return fail(Status::InvalidInput, "set_applied_force: no model loaded");
    const int id = detail::lookup(m_, mjOBJ_BODY, body);
    if (id < 0) return fail(Status::InvalidInput, "body '%s' not found", detail::safe_name(body));
    if (id == 0) return fail(Status::InvalidInput, "set_applied_force: '%s' is the world body", body);
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(force_world(k)) || !std::isfinite(torque_world(k)))
        return fail(Status::InvalidInput, "set_applied_force: non-finite force or torque on body '%s'", body);
    }
    for (int k = 0; k < 3; ++k) {
      d_->xfrc_applied[6 * id + k] = force_world(k);
      d_->xfrc_applied[6 * id + 3 + k] = torque_world(k);
    }
    return Status::Success;
  }

  /// \brief Zero every applied Cartesian force and torque (`d->xfrc_applied`).
  void clear_applied_forces() noexcept {
    if (!loaded()) return;
    for (int i = 0; i < 6 * m_->nbody; ++i) d_->xfrc_applied[i] = 0.0;
  }

  /// \brief Zero-order hold: `d->ctrl = ctrl`, then `steps_per_period(period)` calls of
  /// `mj_step` (MuJoCo's own integrator and timestep). Allocation-free.
  ///
  /// A control outside an actuator's `ctrlrange` is passed on unchanged: MuJoCo clamps
  /// the actuator's input to the range (when `ctrllimited`) inside `mj_step`, without
  /// changing `d->ctrl`.
  /// \param[in] ctrl   nu controls in MuJoCo's actuator order, finite. Pass an evaluated
  ///                   vector (fixed-size, or a preallocated VectorXd): an Eigen expression
  ///                   is evaluated into a temporary VectorXd by `Eigen::Ref`, which allocates.
  /// \param[in] period hold time [s], a positive multiple of `timestep()` (relative
  ///                   tolerance `kPeriodTolerance`)
  /// \return Success; InvalidInput (wrong size, non-finite ctrl, bad period, no model:
  ///         the simulation is untouched); NumericalFailure (instability, see the file
  ///         comment: the state before the call is restored)
  Status step(const Eigen::Ref<const Eigen::VectorXd>& ctrl, double period) {
    if (!loaded()) return fail(Status::InvalidInput, "step: no model loaded");
    if (ctrl.size() != m_->nu)
      return fail(Status::InvalidInput, "step: ctrl has %ld entries, the model has nu = %d",
                  static_cast<long>(ctrl.size()), m_->nu);
    for (Eigen::Index i = 0; i < ctrl.size(); ++i) {
      if (!std::isfinite(ctrl(i))) return fail(Status::InvalidInput, "step: ctrl(%ld) is not finite", static_cast<long>(i));
    }
    const long n = steps_per_period(period);
    if (n < 0)
      return fail(Status::InvalidInput, "step: period %.17g s is not a positive multiple of the timestep %.17g s",
                  period, m_->opt.timestep);

    save_state();
    // MuJoCo resets its warning counters together with the state when it detects an
    // instability and then counts that warning once, so "the counter grew" cannot be
    // read off the counters alone. They are zeroed here and the previous counts added
    // back afterwards (d->warning stays cumulative for the caller).
    int saved_counts[3];
    for (int k = 0; k < 3; ++k) {
      saved_counts[k] = d_->warning[detail::kInstabilityWarnings[k]].number;
      d_->warning[detail::kInstabilityWarnings[k]].number = 0;
    }
    for (int i = 0; i < m_->nu; ++i) d_->ctrl[i] = ctrl(i);

    int bad_warning = -1;
    long failed_at = -1;
    for (long s = 0; s < n; ++s) {
      mj_step(m_, d_);
      for (int k = 0; k < 3 && bad_warning < 0; ++k)
        if (d_->warning[detail::kInstabilityWarnings[k]].number > 0) bad_warning = detail::kInstabilityWarnings[k];
      if (bad_warning >= 0 || !finite(d_->qpos, m_->nq) || !finite(d_->qvel, m_->nv)) {
        failed_at = s;
        break;
      }
    }
    if (failed_at < 0) {
      for (int k = 0; k < 3; ++k) d_->warning[detail::kInstabilityWarnings[k]].number += saved_counts[k];
      return Status::Success;
    }
    const double t_fail = saved_time() + double(failed_at) * m_->opt.timestep;
    // MuJoCo's reset (if it happened) zeroed every counter; the failure stays counted.
    restore_state();
    for (int k = 0; k < 3; ++k) d_->warning[detail::kInstabilityWarnings[k]].number += saved_counts[k];
    mj_forward(m_, d_);
    if (bad_warning >= 0) {
      return fail(Status::NumericalFailure,
                  "step: MuJoCo reported %s in mj_step %ld of %ld (t = %.6g s); state before the step restored",
                  bad_warning == mjWARN_BADQPOS ? "a bad qpos" : bad_warning == mjWARN_BADQVEL ? "a bad qvel" : "a bad qacc",
                  failed_at + 1, n, t_fail);
    }
    return fail(Status::NumericalFailure,
                "step: non-finite qpos/qvel after mj_step %ld of %ld (t = %.6g s); state before the step restored",
                failed_at + 1, n, t_fail);
  }

 private:
  template <typename S>
  friend class CartPoleMap;
  template <typename S>
  friend class QuadrotorMap;

  /// Keep a message (also used by the maps' bind, hence const: the buffer is diagnostic).
  RTOC_MUJOCO_PRINTF(3, 4)
  Status fail(Status status, const char* fmt, ...) const noexcept {
    va_list args;
    va_start(args, fmt);
    std::vsnprintf(error_, kErrorCapacity, fmt, args);
    va_end(args);
    return status;
  }

  void take(MujocoSim& other) noexcept {
    m_ = other.m_;
    d_ = other.d_;
    snapshot_ = std::move(other.snapshot_);
    std::memcpy(error_, other.error_, kErrorCapacity);
    other.m_ = nullptr;
    other.d_ = nullptr;
    other.snapshot_.clear();
    other.error_[0] = '\0';
  }

  static bool finite(const mjtNum* v, int n) noexcept {
    for (int i = 0; i < n; ++i)
      if (!std::isfinite(v[i])) return false;
    return true;
  }

  // Snapshot layout: time | qpos | qvel | act | qacc_warmstart | ctrl | qfrc_applied |
  // xfrc_applied | mocap_pos | mocap_quat | userdata. Everything mj_resetData overwrites
  // that defines the simulation's future.
  std::size_t snapshot_size() const noexcept {
    const mjModel* m = m_;
    return std::size_t(1 + m->nq + 3 * m->nv + m->na + m->nu + 6 * m->nbody + 7 * m->nmocap + m->nuserdata);
  }

  template <bool Save>
  void copy_state() noexcept {
    mjtNum* buf = snapshot_.data();
    auto move = [&buf](mjtNum* field, int n) {
      for (int i = 0; i < n; ++i) {
        if constexpr (Save) buf[i] = field[i];
        else field[i] = buf[i];
      }
      buf += n;
    };
    move(&d_->time, 1);
    move(d_->qpos, m_->nq);
    move(d_->qvel, m_->nv);
    move(d_->act, m_->na);
    move(d_->qacc_warmstart, m_->nv);
    move(d_->ctrl, m_->nu);
    move(d_->qfrc_applied, m_->nv);
    move(d_->xfrc_applied, 6 * m_->nbody);
    move(d_->mocap_pos, 3 * m_->nmocap);
    move(d_->mocap_quat, 4 * m_->nmocap);
    move(d_->userdata, m_->nuserdata);
  }
  void save_state() noexcept { copy_state<true>(); }
  void restore_state() noexcept { copy_state<false>(); }
  double saved_time() const noexcept { return snapshot_.empty() ? 0.0 : snapshot_[0]; }

  mjModel* m_ = nullptr;
  mjData* d_ = nullptr;
  std::vector<mjtNum> snapshot_;
  mutable char error_[kErrorCapacity];
};

namespace detail {

/// Checks shared by the maps' bind(): a joint of the given type, by name.
inline Status bind_joint(const MujocoSim& sim, const char* name, int type, const char* type_name, int& qpos_adr,
                         int& dof_adr, char* err, std::size_t err_size) {
  const mjModel* m = sim.model();
  const int id = lookup(m, mjOBJ_JOINT, name);
  if (id < 0) {
    format_message(err, err_size, "joint '%s' not found", safe_name(name));
    return Status::InvalidInput;
  }
  if (m->jnt_type[id] != type) {
    format_message(err, err_size, "joint '%s' is not a %s joint", name, type_name);
    return Status::InvalidInput;
  }
  qpos_adr = m->jnt_qposadr[id];
  dof_adr = m->jnt_dofadr[id];
  return Status::Success;
}

/// An actuator by name; its index is its position in `d->ctrl`.
inline Status bind_actuator(const MujocoSim& sim, const char* name, int& ctrl_index, char* err,
                            std::size_t err_size) {
  const int id = lookup(sim.model(), mjOBJ_ACTUATOR, name);
  if (id < 0) {
    format_message(err, err_size, "actuator '%s' not found", safe_name(name));
    return Status::InvalidInput;
  }
  ctrl_index = id;
  return Status::Success;
}

}  // namespace detail

/// \brief rtoc's cart-pole state and input <-> a MuJoCo slide joint, hinge joint and motor.
///
/// `x = [p, theta, pdot, thetadot] = [qpos[slider], qpos[hinge], qvel[slider], qvel[hinge]]`,
/// `u = ctrl[force]`. The map copies numbers; the MJCF must realise rtoc's conventions
/// (examples/cartpole/cartpole.xml does): the slider moves the cart along world +x, the
/// hinge is at the cart's origin with axis (0, -1, 0) and the pole's point mass at
/// (0, 0, -l) in the pole frame, so that it sits at (p + l sin(theta), -l cos(theta)) in
/// the x-z plane (theta = 0 hanging down, pi upright), and the actuator is a motor with
/// gear 1 on the slider (ctrl = horizontal force on the cart [N]).
/// \tparam S float or double (MuJoCo computes in double; values are converted)
template <typename S = double>
class CartPoleMap {
 public:
  using Model = models::CartPole<S>;      ///< the rtoc model the map is for
  using State = typename Model::State;    ///< `[p, theta, pdot, thetadot]` [m, rad, m/s, rad/s]
  using Input = typename Model::Input;    ///< cart force [N]

  ///@{
  /// qpos / qvel address of the slider (-1 before the first successful `bind`)
  int slider_qpos = -1, slider_dof = -1;
  ///@}
  ///@{
  /// qpos / qvel address of the hinge (-1 before the first successful `bind`)
  int hinge_qpos = -1, hinge_dof = -1;
  ///@}
  int force_ctrl = -1;                    ///< index of the force actuator in d->ctrl

  /// \brief Look up the joints and the actuator.
  /// \return Success; InvalidInput when nothing is loaded, a name is missing, a joint
  ///         has the wrong type or the actuator does not drive the slider (the map is
  ///         left unchanged; the message is in `error()` and in `sim.error()`)
  Status bind(const MujocoSim& sim, const char* slider = "slider", const char* hinge = "hinge",
              const char* force = "force") {
    char err[256] = "";
    const Status s = try_bind(sim, slider, hinge, force, err, sizeof err);
    if (s != Status::Success) {
      std::memcpy(error_, err, sizeof error_);
      error_[sizeof error_ - 1] = '\0';
      sim.fail(s, "%s", err);
    }
    return s;
  }

  /// True once a `bind` has succeeded (a later failed `bind` keeps the previous binding).
  bool bound() const noexcept { return force_ctrl >= 0; }
  /// \brief Message of the last failed `bind` ("" before any).
  const char* error() const noexcept { return error_; }

  /// \brief `qpos`, `qvel` <- x, then `mj_forward` (other coordinates are untouched).
  void write(const State& x, MujocoSim& sim) const noexcept {
    assert(bound() && sim.loaded() && "CartPoleMap: bind() first");
    set(x, sim);
    mj_forward(sim.model(), sim.data());
  }

  /// \brief x <- `qpos`, `qvel`.
  State read(const MujocoSim& sim) const noexcept {
    assert(bound() && sim.loaded() && "CartPoleMap: bind() first");
    const mjData* d = sim.data();
    return State(S(d->qpos[slider_qpos]), S(d->qpos[hinge_qpos]), S(d->qvel[slider_dof]), S(d->qvel[hinge_dof]));
  }

  /// \brief `xdot = [pdot, thetadot, pddot, thetaddot]` from `qvel` and `qacc`: MuJoCo's
  /// `f(x, u)` once `forward()` (or `write`, or a step) has run.
  State read_derivative(const MujocoSim& sim) const noexcept {
    assert(bound() && sim.loaded() && "CartPoleMap: bind() first");
    const mjData* d = sim.data();
    return State(S(d->qvel[slider_dof]), S(d->qvel[hinge_dof]), S(d->qacc[slider_dof]), S(d->qacc[hinge_dof]));
  }

  /// \brief `d->ctrl[force] = u` (for `mj_forward`; `MujocoSim::step` takes a ctrl vector).
  void write_input(const Input& u, MujocoSim& sim) const noexcept {
    assert(bound() && sim.loaded() && "CartPoleMap: bind() first");
    sim.data()->ctrl[force_ctrl] = double(u(0));
  }

  /// \brief `ctrl[force] = u` in a full ctrl vector (size nu) for `MujocoSim::step`.
  void input_to_ctrl(const Input& u, Eigen::Ref<Eigen::VectorXd> ctrl) const noexcept {
    assert(bound() && force_ctrl < ctrl.size() && "CartPoleMap: bind() first; ctrl needs nu entries");
    ctrl(force_ctrl) = double(u(0));
  }

 private:
  Status try_bind(const MujocoSim& sim, const char* slider, const char* hinge, const char* force, char* err,
                  std::size_t n) {
    if (!sim.loaded()) {
      detail::format_message(err, n, "bind: no model loaded");
      return Status::InvalidInput;
    }
    int sq = -1, sd = -1, hq = -1, hd = -1, fc = -1;
    Status s = detail::bind_joint(sim, slider, mjJNT_SLIDE, "slide", sq, sd, err, n);
    if (s == Status::Success) s = detail::bind_joint(sim, hinge, mjJNT_HINGE, "hinge", hq, hd, err, n);
    if (s == Status::Success) s = detail::bind_actuator(sim, force, fc, err, n);
    if (s != Status::Success) return s;
    const mjModel* m = sim.model();
    if (m->actuator_trntype[fc] != mjTRN_JOINT || m->actuator_trnid[2 * fc] != detail::lookup(m, mjOBJ_JOINT, slider)) {
      detail::format_message(err, n, "actuator '%s' does not act on joint '%s'", force, slider);
      return Status::InvalidInput;
    }
    slider_qpos = sq;
    slider_dof = sd;
    hinge_qpos = hq;
    hinge_dof = hd;
    force_ctrl = fc;
    return Status::Success;
  }

  void set(const State& x, MujocoSim& sim) const noexcept {
    mjData* d = sim.data();
    d->qpos[slider_qpos] = double(x(0));
    d->qpos[hinge_qpos] = double(x(1));
    d->qvel[slider_dof] = double(x(2));
    d->qvel[hinge_dof] = double(x(3));
  }

  char error_[256] = {};
};

/// \brief rtoc's quadrotor state and rotor thrusts <-> a MuJoCo free joint and four actuators.
///
/// `x = [p, q, v, omega]` with p the position (world), q = (w, x, y, z) body->world,
/// v the velocity (world), omega the angular velocity (body frame). MuJoCo's free joint
/// has `qpos = [pos, quat (w, x, y, z)]` (the same rotation: body frame to world) and
/// `qvel = [linear velocity of the body origin in the world frame, angular velocity in
/// the body frame]` (MuJoCo 2.2.2; unchanged since), so the map is a copy, provided the
/// body's centre of mass is at its origin (checked by `bind`). `u = [T1..T4]`,
/// `ctrl[thrustI] = TI`; the actuators' gears and sites must realise rtoc's mixer (see
/// examples/quadrotor/quadrotor.xml). `write` does not normalise q (MuJoCo normalises
/// a copy in its kinematics and qpos in its integrator).
/// \tparam S float or double
template <typename S = double>
class QuadrotorMap {
 public:
  using Model = models::Quadrotor<S>;     ///< the rtoc model the map is for
  using State = typename Model::State;    ///< `[p(3), q(4), v(3), omega(3)]` (see the class comment)
  using Input = typename Model::Input;    ///< rotor thrusts T1..T4 [N]

  int qpos_adr = -1;                      ///< qpos address of the free joint (7 numbers)
  int dof_adr = -1;                       ///< qvel address of the free joint (6 numbers)
  int thrust_ctrl[4] = {-1, -1, -1, -1};  ///< indices of the rotor actuators in d->ctrl

  /// \brief Look up the free joint and the four rotor actuators.
  /// \return Success; InvalidInput when nothing is loaded, a name is missing, the joint
  ///         is not a free joint or the body's centre of mass is off its origin (the map
  ///         is left unchanged; the message is in `error()` and in `sim.error()`)
  Status bind(const MujocoSim& sim, const char* free_joint = "root", const char* thrust1 = "thrust1",
              const char* thrust2 = "thrust2", const char* thrust3 = "thrust3", const char* thrust4 = "thrust4") {
    char err[256] = "";
    const char* names[4] = {thrust1, thrust2, thrust3, thrust4};
    const Status s = try_bind(sim, free_joint, names, err, sizeof err);
    if (s != Status::Success) {
      std::memcpy(error_, err, sizeof error_);
      error_[sizeof error_ - 1] = '\0';
      sim.fail(s, "%s", err);
    }
    return s;
  }

  /// True once a `bind` has succeeded (a later failed `bind` keeps the previous binding).
  bool bound() const noexcept { return qpos_adr >= 0; }
  /// \brief Message of the last failed `bind` ("" before any).
  const char* error() const noexcept { return error_; }

  /// \brief `qpos`, `qvel` of the free joint <- x, then `mj_forward`.
  void write(const State& x, MujocoSim& sim) const noexcept {
    assert(bound() && sim.loaded() && "QuadrotorMap: bind() first");
    mjData* d = sim.data();
    for (int i = 0; i < 7; ++i) d->qpos[qpos_adr + i] = double(x(i));
    for (int i = 0; i < 6; ++i) d->qvel[dof_adr + i] = double(x(7 + i));
    mj_forward(sim.model(), sim.data());
  }

  /// \brief x <- `qpos`, `qvel` of the free joint.
  State read(const MujocoSim& sim) const noexcept {
    assert(bound() && sim.loaded() && "QuadrotorMap: bind() first");
    const mjData* d = sim.data();
    State x;
    for (int i = 0; i < 7; ++i) x(i) = S(d->qpos[qpos_adr + i]);
    for (int i = 0; i < 6; ++i) x(7 + i) = S(d->qvel[dof_adr + i]);
    return x;
  }

  /// \brief `xdot = [v, 0.5 q ⊗ (0, omega), vdot, omegadot]`, with `vdot = qacc[0:3]`
  /// (world frame) and `omegadot = qacc[3:6]` (the time derivative of the body-frame
  /// angular velocity): MuJoCo's `f(x, u)` once `forward()` (or `write`) has run.
  State read_derivative(const MujocoSim& sim) const noexcept {
    const mjData* d = sim.data();
    const State x = read(sim);
    State xdot;
    xdot.template head<3>() = x.template segment<3>(7);
    const Quat<S> q = x.template segment<4>(3);
    xdot.template segment<4>(3) = S(0.5) * quat_multiply<S>(q, Quat<S>(S(0), x(10), x(11), x(12)));
    for (int i = 0; i < 6; ++i) xdot(7 + i) = S(d->qacc[dof_adr + i]);
    return xdot;
  }

  /// \brief `d->ctrl[thrustI] = u(I-1)`.
  void write_input(const Input& u, MujocoSim& sim) const noexcept {
    assert(bound() && sim.loaded() && "QuadrotorMap: bind() first");
    for (int i = 0; i < 4; ++i) sim.data()->ctrl[thrust_ctrl[i]] = double(u(i));
  }

  /// \brief `ctrl[thrustI] = u(I-1)` in a full ctrl vector (size nu) for `MujocoSim::step`.
  void input_to_ctrl(const Input& u, Eigen::Ref<Eigen::VectorXd> ctrl) const noexcept {
    assert(bound() && "QuadrotorMap: bind() first");
    for (int i = 0; i < 4; ++i) ctrl(thrust_ctrl[i]) = double(u(i));
  }

 private:
  Status try_bind(const MujocoSim& sim, const char* free_joint, const char* const names[4], char* err,
                  std::size_t n) {
    if (!sim.loaded()) {
      detail::format_message(err, n, "bind: no model loaded");
      return Status::InvalidInput;
    }
    int qa = -1, da = -1, tc[4] = {-1, -1, -1, -1};
    Status s = detail::bind_joint(sim, free_joint, mjJNT_FREE, "free", qa, da, err, n);
    for (int i = 0; i < 4 && s == Status::Success; ++i) s = detail::bind_actuator(sim, names[i], tc[i], err, n);
    if (s != Status::Success) return s;
    // v in rtoc is the centre-of-mass velocity; MuJoCo's is that of the body origin.
    const mjModel* m = sim.model();
    const int body = m->jnt_bodyid[detail::lookup(m, mjOBJ_JOINT, free_joint)];
    const mjtNum* ipos = m->body_ipos + 3 * body;
    if (std::abs(ipos[0]) + std::abs(ipos[1]) + std::abs(ipos[2]) > 1e-12) {
      detail::format_message(err, n, "body of free joint '%s' has its centre of mass at (%g, %g, %g), not at its origin",
                             free_joint, ipos[0], ipos[1], ipos[2]);
      return Status::InvalidInput;
    }
    qpos_adr = qa;
    dof_adr = da;
    for (int i = 0; i < 4; ++i) thrust_ctrl[i] = tc[i];
    return Status::Success;
  }

  char error_[256] = {};
};

#undef RTOC_MUJOCO_PRINTF

}  // namespace rtoc::ext
