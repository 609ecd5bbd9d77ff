#pragma once
/// \file
/// \brief `rtoc::ext::load_cartpole`, `rtoc::ext::load_quadrotor`: the parameters of
/// rtoc's cart-pole and quadrotor models read from a URDF file (or string) with urdfdom.
///
/// Enabled by the optional CMake target `rtoc::urdf` (urdfdom's CMake package found). A
/// set-up tool: a load parses XML and allocates; it is not for a control loop. It never
/// throws: urdfdom's own exceptions (and `std::bad_alloc`) are caught inside and become
/// `Status::InvalidInput` with the exception's text, so this header needs exceptions
/// enabled (unlike the rest of rtoc, which also builds with `-fno-exceptions`).
///
/// ## What is read (docs/ext_urdf.md has the full table)
/// Cart-pole (`models::CartPole`, a point mass on a massless rod):
/// - `cart_mass`   = `<mass>` of link `cart`;
/// - `pole_mass`   = `<mass>` of link `pole`;
/// - `pole_length` = distance of the `pole` link's `<inertial><origin>` from the axis of
///   joint `hinge` (the `pole` link frame is the hinge frame); rejected when 0;
/// - `CartPoleLimits` = `<limit lower upper effort>` of the prismatic joint `slider`:
///   the rail interval of the cart position `p` (the slider's joint coordinate) and the
///   bound on |u| [N].
/// The slider's axis must point along +x of the root link (composed through the fixed
/// joints above it; URDF's world frame has z up, gravity along -z), the hinge
/// (`revolute` or `continuous`) must have `cart` as parent and `pole` as child, and its
/// axis must be perpendicular to the rail and to gravity (along +-y), i.e. the pole
/// swings in the vertical x-z plane of the model. Not read: the cart's and the pole's
/// rotational inertia (the cart only translates; the model's pole has none), the
/// velocity limit, masses of any other link, and gravity (the model keeps its
/// `gravity`). The joint angle of `hinge` is *not* mapped to the model's theta
/// (theta = 0 hanging down): with the pole's centre of mass straight below the hinge at
/// joint angle 0 and the axis along -y (as in examples/cartpole/cartpole.urdf),
/// theta equals the joint angle; with the axis along +y, theta = -angle.
///
/// Quadrotor (`models::Quadrotor`, "+" layout):
/// - `mass` = `<mass>` of link `base_link`;
/// - `inertia` = the diagonal of base_link's inertia tensor, rotated from the
///   `<inertial>` frame into the link frame; products of inertia must vanish (|off| <=
///   1e-12 max diagonal): the model uses diag(J). The tensor must be physical
///   (positive diagonal, triangle inequality within 1e-12 relative);
/// - `arm_length` = distance, in the link's x-y plane, from the centre of mass (the
///   inertial origin) to the origins of the joints `rotor1`..`rotor4` (children of
///   `base_link`; fixed, continuous or revolute). Their heights do not matter (a thrust
///   T along body z at r gives the moment r x (0, 0, T) = (r_y T, -r_x T, 0)). Matching
///   that against the mixer rows Mx = L (-T2 + T4), My = L (T1 - T3) places
///   rotor1 at -x, rotor2 at -y, rotor3 at +x, rotor4 at +y (each within 1e-9 relative
///   of its axis); the four distances must agree within 1e-9 relative, and the arm
///   length is their mean.
/// Not read: `yaw_coefficient` (URDF has no field for k_m / k_f) and `gravity` keep the
/// model's values; rotor orientations (thrust is along body z) and the masses of other
/// links (lump them into base_link). rtoc's body frame is at the centre of mass with
/// base_link's axes.
///
/// ## Errors
/// Every loader returns `Status::Success` or `Status::InvalidInput` and, when `err` is
/// not null, writes a message naming the element (``"joint 'slider': type revolute,
/// expected prismatic"``, ``"link 'pole': no <inertial>"``, ``"not a URDF or file not found:
/// 'x.urdf': urdfdom: File x.urdf does not exist"``; empty on success). On failure the outputs are untouched.
/// A document urdfdom parses but logs errors about (e.g. an `<inertial>` without
/// `<inertia>`, which urdfdom drops) is rejected too.
///
/// urdfdom reports its reasons through console_bridge: while a load runs, it installs
/// its own console_bridge output handler, which keeps urdfdom's error messages (and
/// passes every other message on to the previous handler), and restores the previous
/// handler afterwards (console_bridge's one-level "previous handler" slot then also
/// points at it). Loads are serialised by a mutex of this header; a thread that swaps
/// console_bridge's handler concurrently with a load is not supported.

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <exception>
#include <mutex>
#include <string>

#include "rtoc/core/status.hpp"
#include "rtoc/models/cartpole.hpp"
#include "rtoc/models/quadrotor.hpp"

namespace rtoc::ext {

/// \brief Why a load failed (a NUL-terminated message; empty after a success).
struct UrdfError {
  char message[512] = {};  ///< the message, truncated to 511 characters and NUL-terminated
};

/// \brief Rail and actuator limits of the cart-pole, from the `<limit>` of joint `slider`.
/// Defaults are the values of examples/cartpole/cartpole.urdf.
template <class S = double>
struct CartPoleLimits {
  S rail_lower = S(-2.4);  ///< lowest cart position p [m]
  S rail_upper = S(2.4);   ///< highest cart position p [m], > rail_lower
  S effort = S(10);        ///< bound on |u| [N], > 0
};

namespace detail {

/// Relative tolerance of the geometric checks (axis directions, rotor placement, equal
/// arms): the data of a URDF written with >= 10 significant digits meet it.
inline constexpr double kUrdfGeometryTol = 1e-9;
/// Relative tolerance on the products of inertia and the triangle inequality: rounding
/// of the inertial-frame rotation is ~1e-16, so only deliberate values exceed it.
inline constexpr double kUrdfInertiaTol = 1e-12;

/// Writes the printf-style message (when `err` is not null); returns InvalidInput.
#if defined(__GNUC__)
__attribute__((format(printf, 2, 3))) inline Status urdf_fail(UrdfError* err, const char* fmt, ...) noexcept;
#endif
inline Status urdf_fail(UrdfError* err, const char* fmt, ...) noexcept {
  if (err != nullptr) {
    std::va_list args;
    va_start(args, fmt);
    std::vsnprintf(err->message, sizeof(err->message), fmt, args);
    va_end(args);
  }
  return Status::InvalidInput;
}

/// console_bridge handler active during a parse: keeps urdfdom's errors (logged from
/// its sources under urdf_parser/), forwards everything else to the previous handler
/// at the level the caller had set.
class UrdfParseCapture final : public console_bridge::OutputHandler {
 public:
  UrdfParseCapture(console_bridge::OutputHandler* previous, console_bridge::LogLevel previous_level)
      : previous_(previous), previous_level_(previous_level) {}

  void log(const std::string& text, console_bridge::LogLevel level, const char* filename, int line) override {
    if (level == console_bridge::CONSOLE_BRIDGE_LOG_ERROR && filename != nullptr &&
        std::strstr(filename, "urdf_parser") != nullptr) {
      if (!errors_.empty()) errors_ += "; ";
      errors_ += text;
      return;
    }
    if (previous_ != nullptr && level >= previous_level_) previous_->log(text, level, filename, line);
  }

  const std::string& errors() const noexcept { return errors_; }

 private:
  console_bridge::OutputHandler* previous_;
  console_bridge::LogLevel previous_level_;
  std::string errors_;
};

/// Installs a capture for its lifetime; the destructor restores handler and level.
class UrdfCaptureScope {
 public:
  UrdfCaptureScope(UrdfParseCapture& capture, console_bridge::OutputHandler* previous,
                   console_bridge::LogLevel previous_level)
      : previous_(previous), previous_level_(previous_level) {
    console_bridge::useOutputHandler(&capture);
    // Errors must reach the capture even when the caller silenced console_bridge.
    if (previous_level_ > console_bridge::CONSOLE_BRIDGE_LOG_ERROR)
      console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_ERROR);
  }
  ~UrdfCaptureScope() {
    // Twice, so that console_bridge's "previous handler" slot does not keep a pointer
    // to the capture, which dies with the load.
    console_bridge::useOutputHandler(previous_);
    console_bridge::useOutputHandler(previous_);
    console_bridge::setLogLevel(previous_level_);
  }
  UrdfCaptureScope(const UrdfCaptureScope&) = delete;
  UrdfCaptureScope& operator=(const UrdfCaptureScope&) = delete;

 private:
  console_bridge::OutputHandler* previous_;
  console_bridge::LogLevel previous_level_;
};

inline std::mutex& urdf_parse_mutex() {
  static std::mutex m;
  return m;
}

/// Parses a file (`from_file`) or an XML string. Null (and a message) when urdfdom
/// returns no model or logged an error while parsing.
inline urdf::ModelInterfaceSharedPtr parse_urdf(const char* source, bool from_file, UrdfError* err) {
  if (source == nullptr) {
    urdf_fail(err, "%s", from_file ? "null URDF path" : "null URDF string");
    return nullptr;
  }
  std::lock_guard<std::mutex> lock(urdf_parse_mutex());
  console_bridge::OutputHandler* const previous = console_bridge::getOutputHandler();
  const console_bridge::LogLevel previous_level = console_bridge::getLogLevel();
  UrdfParseCapture capture(previous, previous_level);
  urdf::ModelInterfaceSharedPtr model;
  {
    UrdfCaptureScope scope(capture, previous, previous_level);
    model = from_file ? urdf::parseURDFFile(source) : urdf::parseURDF(source);
  }
  if (model == nullptr || !capture.errors().empty()) {
    const char* reason = capture.errors().empty() ? "no reason given" : capture.errors().c_str();
    if (from_file)
      urdf_fail(err, "not a URDF or file not found: '%s': urdfdom: %s", source, reason);
    else
      urdf_fail(err, "not a URDF: urdfdom: %s", reason);
    return nullptr;
  }
  return model;
}

inline const char* urdf_joint_type_name(int type) noexcept {
  switch (type) {
    case urdf::Joint::REVOLUTE: return "revolute";
    case urdf::Joint::CONTINUOUS: return "continuous";
    case urdf::Joint::PRISMATIC: return "prismatic";
    case urdf::Joint::FLOATING: return "floating";
    case urdf::Joint::PLANAR: return "planar";
    case urdf::Joint::FIXED: return "fixed";
    default: return "unknown";
  }
}

inline Eigen::Vector3d urdf_vec(const urdf::Vector3& v) noexcept { return Eigen::Vector3d(v.x, v.y, v.z); }

/// Rotation matrix of a URDF pose (its quaternion, normalised). False for a zero or
/// non-finite quaternion.
inline bool urdf_rotation(const urdf::Rotation& r, Eigen::Matrix3d& out) noexcept {
  Eigen::Quaterniond q(r.w, r.x, r.y, r.z);
  const double n = q.norm();
  if (!(n > 0.0) || !std::isfinite(n)) return false;
  out = q.normalized().toRotationMatrix();
  return true;
}

inline Status urdf_link(const urdf::ModelInterface& model, const char* name, urdf::LinkConstSharedPtr& link,
                        UrdfError* err) {
  link = model.getLink(name);
  if (link == nullptr) return urdf_fail(err, "no link '%s'", name);
  return Status::Success;
}

inline Status urdf_joint(const urdf::ModelInterface& model, const char* name, urdf::JointConstSharedPtr& joint,
                         UrdfError* err) {
  joint = model.getJoint(name);
  if (joint == nullptr) return urdf_fail(err, "no joint '%s'", name);
  return Status::Success;
}

/// The link's `<inertial>` and a positive, finite mass.
inline Status urdf_inertial(const urdf::Link& link, const urdf::Inertial*& inertial, UrdfError* err) {
  inertial = link.inertial.get();
  if (inertial == nullptr) return urdf_fail(err, "link '%s': no <inertial>", link.name.c_str());
  if (!(inertial->mass > 0.0) || !std::isfinite(inertial->mass))
    return urdf_fail(err, "link '%s': <mass> %g must be positive and finite", link.name.c_str(), inertial->mass);
  return Status::Success;
}

/// Unit axis of a joint, in the joint frame. InvalidInput for a zero or non-finite axis.
inline Status urdf_axis(const urdf::Joint& joint, Eigen::Vector3d& axis, UrdfError* err) {
  axis = urdf_vec(joint.axis);
  const double n = axis.norm();
  if (!(n > 0.0) || !std::isfinite(n))
    return urdf_fail(err, "joint '%s': <axis> (%g %g %g) is not a direction", joint.name.c_str(), axis(0), axis(1),
                     axis(2));
  axis /= n;
  return Status::Success;
}

inline Status urdf_origin_rotation(const urdf::Joint& joint, Eigen::Matrix3d& r, UrdfError* err) {
  if (!urdf_rotation(joint.parent_to_joint_origin_transform.rotation, r))
    return urdf_fail(err, "joint '%s': <origin> rotation is not finite", joint.name.c_str());
  return Status::Success;
}

/// Orientation of link `name` in the root link's frame, composed through the joints
/// above it, which must all be fixed.
inline Status urdf_frame_in_root(const urdf::ModelInterface& model, const std::string& name, Eigen::Matrix3d& r_root,
                                 UrdfError* err) {
  r_root.setIdentity();
  urdf::LinkConstSharedPtr link = model.getLink(name);
  if (link == nullptr) return urdf_fail(err, "no link '%s'", name.c_str());
  while (link->parent_joint != nullptr) {
    const urdf::Joint& j = *link->parent_joint;
    if (j.type != urdf::Joint::FIXED)
      return urdf_fail(err, "joint '%s' (%s) between the root link and '%s' must be fixed", j.name.c_str(),
                       urdf_joint_type_name(j.type), name.c_str());
    Eigen::Matrix3d rj = Eigen::Matrix3d::Identity();
    const Status s = urdf_origin_rotation(j, rj, err);
    if (s != Status::Success) return s;
    r_root = rj * r_root;
    link = model.getLink(j.parent_link_name);
    if (link == nullptr) return urdf_fail(err, "no link '%s'", j.parent_link_name.c_str());
  }
  return Status::Success;
}

/// True when unit vector `v` is within `tol` of `+dir` (unit).
inline bool urdf_along(const Eigen::Vector3d& v, const Eigen::Vector3d& dir, double tol) noexcept {
  return v.dot(dir) > 0.0 && (v - v.dot(dir) * dir).norm() <= tol;
}

/// Cart-pole parameters, in double, before conversion to the model's scalar.
struct CartPoleUrdfData {
  double cart_mass, pole_mass, pole_length, rail_lower, rail_upper, effort;
};

inline Status read_cartpole(const urdf::ModelInterface& model, CartPoleUrdfData& out, UrdfError* err) {
  Status s;
  urdf::LinkConstSharedPtr cart, pole;
  urdf::JointConstSharedPtr slider, hinge;
  if ((s = urdf_link(model, "cart", cart, err)) != Status::Success) return s;
  if ((s = urdf_link(model, "pole", pole, err)) != Status::Success) return s;
  if ((s = urdf_joint(model, "slider", slider, err)) != Status::Success) return s;
  if ((s = urdf_joint(model, "hinge", hinge, err)) != Status::Success) return s;

  // Masses.
  const urdf::Inertial *cart_inertial = nullptr, *pole_inertial = nullptr;
  if ((s = urdf_inertial(*cart, cart_inertial, err)) != Status::Success) return s;
  if ((s = urdf_inertial(*pole, pole_inertial, err)) != Status::Success) return s;

  // The slider: prismatic, carries the cart, limits.
  if (slider->type != urdf::Joint::PRISMATIC)
    return urdf_fail(err, "joint 'slider': type %s, expected prismatic", urdf_joint_type_name(slider->type));
  if (slider->child_link_name != "cart")
    return urdf_fail(err, "joint 'slider': child link '%s', expected 'cart'", slider->child_link_name.c_str());
  if (slider->limits == nullptr) return urdf_fail(err, "joint 'slider': no <limit>");
  const urdf::JointLimits& lim = *slider->limits;
  if (!std::isfinite(lim.lower) || !std::isfinite(lim.upper) || !(lim.lower < lim.upper))
    return urdf_fail(err, "joint 'slider': <limit> lower %g must be below upper %g", lim.lower, lim.upper);
  if (!(lim.effort > 0.0) || !std::isfinite(lim.effort))
    return urdf_fail(err, "joint 'slider': <limit> effort %g must be positive and finite", lim.effort);

  // The hinge: revolute or continuous, from cart to pole.
  if (hinge->type != urdf::Joint::REVOLUTE && hinge->type != urdf::Joint::CONTINUOUS)
    return urdf_fail(err, "joint 'hinge': type %s, expected revolute or continuous", urdf_joint_type_name(hinge->type));
  if (hinge->parent_link_name != "cart")
    return urdf_fail(err, "joint 'hinge': parent link '%s', expected 'cart'", hinge->parent_link_name.c_str());
  if (hinge->child_link_name != "pole")
    return urdf_fail(err, "joint 'hinge': child link '%s', expected 'pole'", hinge->child_link_name.c_str());

  // Directions in the root frame (z up): rail along +x, hinge along +-y.
  // (Initialised only to keep GCC's -Wmaybe-uninitialized quiet; the helpers set them.)
  Eigen::Matrix3d r_root = Eigen::Matrix3d::Identity(), r_slider = r_root, r_hinge = r_root;
  Eigen::Vector3d a_slider = Eigen::Vector3d::UnitX(), a_hinge = a_slider;
  if ((s = urdf_frame_in_root(model, slider->parent_link_name, r_root, err)) != Status::Success) return s;
  if ((s = urdf_origin_rotation(*slider, r_slider, err)) != Status::Success) return s;
  if ((s = urdf_origin_rotation(*hinge, r_hinge, err)) != Status::Success) return s;
  if ((s = urdf_axis(*slider, a_slider, err)) != Status::Success) return s;
  if ((s = urdf_axis(*hinge, a_hinge, err)) != Status::Success) return s;
  const Eigen::Vector3d rail = r_root * r_slider * a_slider;
  if (!urdf_along(rail, Eigen::Vector3d::UnitX(), kUrdfGeometryTol))
    return urdf_fail(err, "joint 'slider': axis (%g %g %g) in the root frame, expected +x", rail(0), rail(1), rail(2));
  const Eigen::Vector3d swing = r_root * r_slider * r_hinge * a_hinge;
  if (!urdf_along(swing, Eigen::Vector3d::UnitY(), kUrdfGeometryTol) &&
      !urdf_along(swing, -Eigen::Vector3d::UnitY(), kUrdfGeometryTol))
    return urdf_fail(err,
                     "joint 'hinge': axis (%g %g %g) in the root frame, expected +-y (perpendicular to the "
                     "rail and to gravity)",
                     swing(0), swing(1), swing(2));

  // Pole length: distance of the point mass from the hinge axis (both in the hinge frame).
  const Eigen::Vector3d com = urdf_vec(pole_inertial->origin.position);
  const double length = (com - com.dot(a_hinge) * a_hinge).norm();
  if (!(length > 0.0) || !std::isfinite(length))
    return urdf_fail(err,
                     "link 'pole': <inertial> origin (%g %g %g) lies on the hinge axis (pole length %g); the "
                     "model needs a point mass off the axis",
                     com(0), com(1), com(2), length);

  out.cart_mass = cart_inertial->mass;
  out.pole_mass = pole_inertial->mass;
  out.pole_length = length;
  out.rail_lower = lim.lower;
  out.rail_upper = lim.upper;
  out.effort = lim.effort;
  return Status::Success;
}

/// Quadrotor parameters, in double, before conversion to the model's scalar.
struct QuadrotorUrdfData {
  double mass, arm_length;
  Eigen::Vector3d inertia;
};

inline Status read_quadrotor(const urdf::ModelInterface& model, QuadrotorUrdfData& out, UrdfError* err) {
  Status s;
  urdf::LinkConstSharedPtr base;
  if ((s = urdf_link(model, "base_link", base, err)) != Status::Success) return s;
  const urdf::Inertial* in = nullptr;
  if ((s = urdf_inertial(*base, in, err)) != Status::Success) return s;

  // Inertia tensor about the centre of mass, rotated into the link frame.
  Eigen::Matrix3d j_in;
  j_in << in->ixx, in->ixy, in->ixz, in->ixy, in->iyy, in->iyz, in->ixz, in->iyz, in->izz;
  Eigen::Matrix3d r_in = Eigen::Matrix3d::Identity();
  if (!j_in.allFinite() || !urdf_rotation(in->origin.rotation, r_in))
    return urdf_fail(err, "link 'base_link': <inertia> or <inertial> origin is not finite");
  const Eigen::Matrix3d j = r_in * j_in * r_in.transpose();
  const Eigen::Vector3d d = j.diagonal();
  if (!(d.minCoeff() > 0.0))
    return urdf_fail(err, "link 'base_link': inertia diagonal (%g %g %g) must be positive", d(0), d(1), d(2));
  const double off = std::max({std::abs(j(0, 1)), std::abs(j(0, 2)), std::abs(j(1, 2))});
  if (off > kUrdfInertiaTol * d.maxCoeff())
    return urdf_fail(err,
                     "link 'base_link': products of inertia (ixy ixz iyz = %g %g %g in the link frame) must "
                     "be zero: the model uses diag(J)",
                     j(0, 1), j(0, 2), j(1, 2));
  for (int i = 0; i < 3; ++i) {
    const double others = d((i + 1) % 3) + d((i + 2) % 3);
    if (d(i) > others * (1.0 + kUrdfInertiaTol))
      return urdf_fail(err,
                       "link 'base_link': inertia (%g %g %g) violates the triangle inequality (not a rigid "
                       "body)",
                       d(0), d(1), d(2));
  }

  // Rotors. A thrust T along body z at r (from the centre of mass) gives the moment
  // r x (0, 0, T) = (r_y T, -r_x T, 0). The mixer's rows Mx = L (-T2 + T4) and
  // My = L (T1 - T3) therefore need rotor1 at (-L, 0), rotor2 at (0, -L),
  // rotor3 at (L, 0) and rotor4 at (0, L).
  static const char* const names[4] = {"rotor1", "rotor2", "rotor3", "rotor4"};
  static const char* const sides[4] = {"-x", "-y", "+x", "+y"};
  const Eigen::Vector2d dirs[4] = {-Eigen::Vector2d::UnitX(), -Eigen::Vector2d::UnitY(), Eigen::Vector2d::UnitX(),
                                   Eigen::Vector2d::UnitY()};
  const Eigen::Vector2d com(in->origin.position.x, in->origin.position.y);
  double arm[4];
  for (int i = 0; i < 4; ++i) {
    urdf::JointConstSharedPtr rotor;
    if ((s = urdf_joint(model, names[i], rotor, err)) != Status::Success) return s;
    if (rotor->type != urdf::Joint::FIXED && rotor->type != urdf::Joint::CONTINUOUS &&
        rotor->type != urdf::Joint::REVOLUTE)
      return urdf_fail(err, "joint '%s': type %s, expected fixed, continuous or revolute", names[i],
                       urdf_joint_type_name(rotor->type));
    if (rotor->parent_link_name != "base_link")
      return urdf_fail(err, "joint '%s': parent link '%s', expected 'base_link'", names[i],
                       rotor->parent_link_name.c_str());
    const urdf::Vector3& p = rotor->parent_to_joint_origin_transform.position;
    const Eigen::Vector2d r = Eigen::Vector2d(p.x, p.y) - com;
    const double along = r.dot(dirs[i]);
    const double across = std::abs(r(0) * dirs[i](1) - r(1) * dirs[i](0));
    if (!std::isfinite(along) || !std::isfinite(across) || !(along > 0.0) || across > kUrdfGeometryTol * along)
      return urdf_fail(err,
                       "joint '%s': origin (x y = %g %g) relative to the centre of mass is not on the %s axis "
                       "of 'base_link' (rtoc's '+' layout: rotor1 -x, rotor2 -y, rotor3 +x, rotor4 +y)",
                       names[i], r(0), r(1), sides[i]);
    arm[i] = r.norm();
  }
  for (int i = 1; i < 4; ++i) {
    if (std::abs(arm[i] - arm[0]) > kUrdfGeometryTol * arm[0])
      return urdf_fail(err, "joint '%s': arm %.12g m differs from rotor1's %.12g m", names[i], arm[i], arm[0]);
  }

  out.mass = in->mass;
  out.inertia = d;
  out.arm_length = ((arm[0] + arm[1]) + (arm[2] + arm[3])) / 4.0;
  return Status::Success;
}

inline void urdf_clear(UrdfError* err) noexcept {
  if (err != nullptr) err->message[0] = '\0';
}

/// Runs `body` (which may throw), mapping any exception to InvalidInput.
template <class Body>
Status urdf_guard(UrdfError* err, Body&& body) noexcept {
  try {
    return body();
  } catch (const std::exception& e) {
    return urdf_fail(err, "urdfdom threw: %s", e.what());
  } catch (...) {
    return urdf_fail(err, "urdfdom threw an unknown exception");
  }
}

template <class S>
Status load_cartpole_impl(const char* source, bool from_file, models::CartPole<S>& model, CartPoleLimits<S>& limits,
                          UrdfError* err) noexcept {
  urdf_clear(err);
  return urdf_guard(err, [&]() -> Status {
    const urdf::ModelInterfaceSharedPtr doc = parse_urdf(source, from_file, err);
    if (doc == nullptr) return Status::InvalidInput;
    CartPoleUrdfData data{};
    const Status s = read_cartpole(*doc, data, err);
    if (s != Status::Success) return s;
    model.cart_mass = static_cast<S>(data.cart_mass);
    model.pole_mass = static_cast<S>(data.pole_mass);
    model.pole_length = static_cast<S>(data.pole_length);
    limits.rail_lower = static_cast<S>(data.rail_lower);
    limits.rail_upper = static_cast<S>(data.rail_upper);
    limits.effort = static_cast<S>(data.effort);
    return Status::Success;
  });
}

template <class S>
Status load_quadrotor_impl(const char* source, bool from_file, models::Quadrotor<S>& model, UrdfError* err) noexcept {
  urdf_clear(err);
  return urdf_guard(err, [&]() -> Status {
    const urdf::ModelInterfaceSharedPtr doc = parse_urdf(source, from_file, err);
    if (doc == nullptr) return Status::InvalidInput;
    QuadrotorUrdfData data{};
    const Status s = read_quadrotor(*doc, data, err);
    if (s != Status::Success) return s;
    model.mass = static_cast<S>(data.mass);
    model.inertia = data.inertia.cast<S>();
    model.arm_length = static_cast<S>(data.arm_length);
    return Status::Success;
  });
}

}  // namespace detail

/// \brief Cart-pole parameters and limits from the URDF file `urdf_path` (see the file
/// comment for what is read). `Success` or `InvalidInput` (message in `*err`); on
/// failure `model` and `limits` are untouched. Only the fields listed are written
/// (`gravity` keeps its value).
template <class S>
Status load_cartpole(const char* urdf_path, models::CartPole<S>& model, CartPoleLimits<S>& limits,
                     UrdfError* err = nullptr) noexcept {
  return detail::load_cartpole_impl(urdf_path, true, model, limits, err);
}

/// \brief As `load_cartpole`, from a URDF document in memory.
template <class S>
Status load_cartpole_from_string(const char* urdf_xml, models::CartPole<S>& model, CartPoleLimits<S>& limits,
                                 UrdfError* err = nullptr) noexcept {
  return detail::load_cartpole_impl(urdf_xml, false, model, limits, err);
}

/// \brief Quadrotor mass, inertia and arm length from the URDF file `urdf_path` (see
/// the file comment). `Success` or `InvalidInput` (message in `*err`); on failure
/// `model` is untouched. `gravity` and `yaw_coefficient` keep their values.
template <class S>
Status load_quadrotor(const char* urdf_path, models::Quadrotor<S>& model, UrdfError* err = nullptr) noexcept {
  return detail::load_quadrotor_impl(urdf_path, true, model, err);
}

/// \brief As `load_quadrotor`, from a URDF document in memory.
template <class S>
Status load_quadrotor_from_string(const char* urdf_xml, models::Quadrotor<S>& model,
                                  UrdfError* err = nullptr) noexcept {
  return detail::load_quadrotor_impl(urdf_xml, false, model, err);
}

}  // namespace rtoc::ext
