// URDF adapter (ext/urdf.hpp): the shipped examples/*.urdf give exactly the numbers
// written in them and hence rtoc's default models; every element the loaders need,
// removed or broken one at a time in an in-memory copy, gives InvalidInput with a
// message naming it and leaves the outputs untouched.
#include <console_bridge/console.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "rtoc/ext/urdf.hpp"

namespace {

using rtoc::Status;
using rtoc::ext::CartPoleLimits;
using rtoc::ext::UrdfError;
template <class S>
using CartPole = rtoc::models::CartPole<S>;
template <class S>
using Quad = rtoc::models::Quadrotor<S>;

const std::string kCartPoleFile = RTOC_EXAMPLES_DIR "/cartpole/cartpole.urdf";
const std::string kQuadFile = RTOC_EXAMPLES_DIR "/quadrotor/quadrotor.urdf";

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// One textual edit of a URDF: `from` must occur exactly `count` times.
struct Edit {
  std::string from, to;
  int count = 1;
};

std::string edited(std::string text, const std::vector<Edit>& edits) {
  for (const Edit& e : edits) {
    int n = 0;
    for (std::size_t pos = text.find(e.from); pos != std::string::npos; pos = text.find(e.from, pos + e.to.size())) {
      text.replace(pos, e.from.size(), e.to);
      ++n;
    }
    EXPECT_EQ(n, e.count) << "edit '" << e.from << "' matched " << n << " times";
  }
  return text;
}

// A variant of a shipped file and the substrings its error message must contain.
struct BrokenCase {
  const char* what;
  std::vector<Edit> edits;
  std::vector<std::string> expect;
};

void expect_message(const UrdfError& err, const std::vector<std::string>& expect) {
  const std::string msg = err.message;
  for (const std::string& sub : expect)
    EXPECT_NE(msg.find(sub), std::string::npos) << "'" << sub << "' not in: " << msg;
}

// Sentinel outputs: every field differs from the files' and the defaults' values.
CartPole<double> cartpole_sentinel() {
  CartPole<double> m;
  m.cart_mass = 7.0;
  m.pole_mass = 3.0;
  m.pole_length = 2.0;
  m.gravity = 1.0;
  return m;
}
CartPoleLimits<double> limits_sentinel() { return {-9.0, 9.0, 99.0}; }
Quad<double> quad_sentinel() {
  Quad<double> m;
  m.mass = 7.0;
  m.gravity = 1.0;
  m.inertia = Quad<double>::V3(1.0, 2.0, 3.0);
  m.arm_length = 4.0;
  m.yaw_coefficient = 0.5;
  return m;
}

// Untouched means bit for bit, hence ==.
void expect_untouched(const CartPole<double>& m, const CartPoleLimits<double>& l) {
  const CartPole<double> s = cartpole_sentinel();
  const CartPoleLimits<double> ls = limits_sentinel();
  EXPECT_EQ(m.cart_mass, s.cart_mass);
  EXPECT_EQ(m.pole_mass, s.pole_mass);
  EXPECT_EQ(m.pole_length, s.pole_length);
  EXPECT_EQ(m.gravity, s.gravity);
  EXPECT_EQ(l.rail_lower, ls.rail_lower);
  EXPECT_EQ(l.rail_upper, ls.rail_upper);
  EXPECT_EQ(l.effort, ls.effort);
}

void expect_untouched(const Quad<double>& m) {
  const Quad<double> s = quad_sentinel();
  EXPECT_EQ(m.mass, s.mass);
  EXPECT_EQ(m.gravity, s.gravity);
  EXPECT_EQ(m.inertia, s.inertia);
  EXPECT_EQ(m.arm_length, s.arm_length);
  EXPECT_EQ(m.yaw_coefficient, s.yaw_coefficient);
}

void expect_cartpole_rejected(const std::string& xml, const std::vector<std::string>& expect) {
  CartPole<double> m = cartpole_sentinel();
  CartPoleLimits<double> l = limits_sentinel();
  UrdfError err;
  EXPECT_EQ(rtoc::ext::load_cartpole_from_string(xml.c_str(), m, l, &err), Status::InvalidInput);
  expect_message(err, expect);
  expect_untouched(m, l);
  // Without an error sink the status is the same.
  EXPECT_EQ(rtoc::ext::load_cartpole_from_string(xml.c_str(), m, l), Status::InvalidInput);
  expect_untouched(m, l);
}

void expect_quad_rejected(const std::string& xml, const std::vector<std::string>& expect) {
  Quad<double> m = quad_sentinel();
  UrdfError err;
  EXPECT_EQ(rtoc::ext::load_quadrotor_from_string(xml.c_str(), m, &err), Status::InvalidInput);
  expect_message(err, expect);
  expect_untouched(m);
}

// ---------------------------------------------------------------- shipped files

// Exact comparisons: urdfdom converts each decimal with the C++ stream library, which
// rounds to nearest like the compiler does for the same literal, and the loader copies
// the double (then casts to S, as the model's own S(0.1) defaults do). The derived
// lengths are exact too: the pole length is |(0, 0, -0.5)| = sqrt(0.25) = 0.5, and each
// rotor arm is sqrt(fl(0.175^2)) = 0.175 (a correctly rounded square root of a correctly
// rounded square returns |x| in binary floating point), and the mean of four equal
// numbers computed as ((a + a) + (a + a)) / 4 is a.
template <class S>
void check_shipped_cartpole() {
  CartPole<S> m;
  m.gravity = S(3);  // not in the file: must be kept
  CartPoleLimits<S> l{S(0), S(0), S(0)};
  UrdfError err;
  err.message[0] = 'x';
  ASSERT_EQ(rtoc::ext::load_cartpole(kCartPoleFile.c_str(), m, l, &err), Status::Success) << err.message;
  EXPECT_STREQ(err.message, "");
  EXPECT_EQ(m.cart_mass, static_cast<S>(1.0));
  EXPECT_EQ(m.pole_mass, static_cast<S>(0.1));
  EXPECT_EQ(m.pole_length, static_cast<S>(0.5));
  EXPECT_EQ(m.gravity, S(3));
  EXPECT_EQ(l.rail_lower, static_cast<S>(-2.4));
  EXPECT_EQ(l.rail_upper, static_cast<S>(2.4));
  EXPECT_EQ(l.effort, static_cast<S>(10.0));
  // The same numbers are rtoc's defaults.
  const CartPole<S> def;
  const CartPoleLimits<S> def_limits;
  EXPECT_EQ(m.cart_mass, def.cart_mass);
  EXPECT_EQ(m.pole_mass, def.pole_mass);
  EXPECT_EQ(m.pole_length, def.pole_length);
  EXPECT_EQ(l.rail_lower, def_limits.rail_lower);
  EXPECT_EQ(l.rail_upper, def_limits.rail_upper);
  EXPECT_EQ(l.effort, def_limits.effort);
  EXPECT_TRUE(m.valid());
}

TEST(UrdfCartPole, ShippedFileGivesTheWrittenValuesExactly) {
  check_shipped_cartpole<double>();
  check_shipped_cartpole<float>();
}

template <class S>
void check_shipped_quadrotor() {
  Quad<S> m;
  m.yaw_coefficient = S(0.02);  // not in the file: must be kept
  m.gravity = S(3);
  m.mass = S(0);
  m.inertia.setZero();
  m.arm_length = S(0);
  UrdfError err;
  ASSERT_EQ(rtoc::ext::load_quadrotor(kQuadFile.c_str(), m, &err), Status::Success) << err.message;
  EXPECT_STREQ(err.message, "");
  EXPECT_EQ(m.mass, static_cast<S>(1.5));
  EXPECT_EQ(m.inertia(0), static_cast<S>(0.029));
  EXPECT_EQ(m.inertia(1), static_cast<S>(0.029));
  EXPECT_EQ(m.inertia(2), static_cast<S>(0.055));
  EXPECT_EQ(m.arm_length, static_cast<S>(0.175));
  EXPECT_EQ(m.yaw_coefficient, S(0.02));
  EXPECT_EQ(m.gravity, S(3));
  const Quad<S> def;
  EXPECT_EQ(m.mass, def.mass);
  EXPECT_EQ(m.inertia, def.inertia);
  EXPECT_EQ(m.arm_length, def.arm_length);
}

TEST(UrdfQuadrotor, ShippedFileGivesTheWrittenValuesExactly) {
  check_shipped_quadrotor<double>();
  check_shipped_quadrotor<float>();
}

// The loaded parameters equal the defaults bit for bit (test above), so the same code
// must give bit-identical dynamics and Jacobians: compared with ==.
template <class S>
void check_cartpole_dynamics() {
  CartPole<S> m;
  CartPoleLimits<S> l;
  ASSERT_EQ(rtoc::ext::load_cartpole(kCartPoleFile.c_str(), m, l), Status::Success);
  const CartPole<S> def;
  const typename CartPole<S>::State states[] = {
      {S(0), S(0), S(0), S(0)}, {S(0.3), S(3.0), S(-0.5), S(1.2)}, {S(-1.9), S(-2.2), S(2.0), S(-4.0)}};
  const S inputs[] = {S(0), S(7.5), S(-10)};
  for (const auto& x : states) {
    for (S u0 : inputs) {
      typename CartPole<S>::Input u;
      u << u0;
      typename CartPole<S>::State a, b;
      m.f(x, u, a);
      def.f(x, u, b);
      EXPECT_EQ(a, b);
      typename CartPole<S>::StateJacobian fa, fb;
      typename CartPole<S>::InputJacobian ga, gb;
      m.jacobians(x, u, fa, ga);
      def.jacobians(x, u, fb, gb);
      EXPECT_EQ(fa, fb);
      EXPECT_EQ(ga, gb);
    }
  }
}

TEST(UrdfCartPole, LoadedModelHasTheDefaultDynamics) {
  check_cartpole_dynamics<double>();
  check_cartpole_dynamics<float>();
}

template <class S>
void check_quadrotor_dynamics() {
  Quad<S> m;
  ASSERT_EQ(rtoc::ext::load_quadrotor(kQuadFile.c_str(), m), Status::Success);
  const Quad<S> def;
  EXPECT_EQ(m.mixer(), def.mixer());
  typename Quad<S>::State tumbling = def.hover_state(typename Quad<S>::V3(S(1), S(-2), S(3)));
  tumbling.template segment<4>(3) = rtoc::Vec<S, 4>(S(0.9), S(0.1), S(-0.3), S(0.2)).normalized();
  tumbling.template segment<3>(7) << S(0.5), S(-1), S(2);
  tumbling.template tail<3>() << S(1.5), S(-0.7), S(3);
  const typename Quad<S>::State states[] = {def.hover_state(), tumbling};
  typename Quad<S>::Input uneven;
  uneven << S(2), S(5), S(1), S(7);
  const typename Quad<S>::Input inputs[] = {def.hover_input(), uneven};
  for (const auto& x : states) {
    for (const auto& u : inputs) {
      typename Quad<S>::State a, b;
      m.f(x, u, a);
      def.f(x, u, b);
      EXPECT_EQ(a, b);
      typename Quad<S>::StateJacobian fa, fb;
      typename Quad<S>::InputJacobian ga, gb;
      m.jacobians(x, u, fa, ga);
      def.jacobians(x, u, fb, gb);
      EXPECT_EQ(fa, fb);
      EXPECT_EQ(ga, gb);
    }
  }
}

TEST(UrdfQuadrotor, LoadedModelHasTheDefaultDynamics) {
  check_quadrotor_dynamics<double>();
  check_quadrotor_dynamics<float>();
}

// ---------------------------------------------------------------- cart-pole variants

const std::string kPoleInertial =
    "    <inertial>\n"
    "      <origin xyz=\"0 0 -0.5\" rpy=\"0 0 0\"/>\n"
    "      <mass value=\"0.1\"/>\n"
    "      <inertia ixx=\"0\" ixy=\"0\" ixz=\"0\" iyy=\"0\" iyz=\"0\" izz=\"0\"/>\n"
    "    </inertial>\n";
const std::string kCartInertial =
    "    <inertial>\n"
    "      <origin xyz=\"0 0 0\" rpy=\"0 0 0\"/>\n"
    "      <mass value=\"1.0\"/>\n"
    "      <inertia ixx=\"0\" ixy=\"0\" ixz=\"0\" iyy=\"0\" iyz=\"0\" izz=\"0\"/>\n"
    "    </inertial>\n";
const std::string kLimit = "<limit lower=\"-2.4\" upper=\"2.4\" effort=\"10\" velocity=\"10\"/>";

TEST(UrdfCartPole, EachMissingOrBrokenElementIsNamed) {
  const std::string base = read_text(kCartPoleFile);
  const std::vector<BrokenCase> cases = {
      {"pole link renamed",
       {{"<link name=\"pole\">", "<link name=\"rod\">"}, {"<child link=\"pole\"/>", "<child link=\"rod\"/>"}},
       {"no link 'pole'"}},
      {"cart link renamed",
       {{"<link name=\"cart\">", "<link name=\"trolley\">"},
        {"<child link=\"cart\"/>", "<child link=\"trolley\"/>"},
        {"<parent link=\"cart\"/>", "<parent link=\"trolley\"/>"}},
       {"no link 'cart'"}},
      // urdfdom itself rejects a joint naming a link that does not exist.
      {"cart link removed", {{"<link name=\"cart\">", "<link name=\"unused\">"}}, {"urdfdom", "cart"}},
      {"pole inertial removed", {{kPoleInertial, ""}}, {"link 'pole': no <inertial>"}},
      {"cart inertial removed", {{kCartInertial, ""}}, {"link 'cart': no <inertial>"}},
      // urdfdom drops such an <inertial> but logs an error: rejected with its message.
      {"pole inertia tensor removed",
       {{"<mass value=\"0.1\"/>\n      <inertia ixx=\"0\" ixy=\"0\" ixz=\"0\" iyy=\"0\" iyz=\"0\" izz=\"0\"/>",
         "<mass value=\"0.1\"/>"}},
       {"urdfdom", "Link [pole]"}},
      {"hinge joint renamed", {{"<joint name=\"hinge\"", "<joint name=\"pivot\""}}, {"no joint 'hinge'"}},
      {"slider joint renamed", {{"<joint name=\"slider\"", "<joint name=\"rail_joint\""}}, {"no joint 'slider'"}},
      // urdfdom refuses a prismatic joint without limits itself.
      {"slider limit removed", {{kLimit, ""}}, {"urdfdom", "slider", "limits"}},
      {"slider revolute",
       {{"<joint name=\"slider\" type=\"prismatic\">", "<joint name=\"slider\" type=\"revolute\">"}},
       {"joint 'slider': type revolute, expected prismatic"}},
      {"hinge fixed",
       {{"<joint name=\"hinge\" type=\"continuous\">", "<joint name=\"hinge\" type=\"fixed\">"}},
       {"joint 'hinge': type fixed, expected revolute or continuous"}},
      {"hinge prismatic",
       {{"<joint name=\"hinge\" type=\"continuous\">", "<joint name=\"hinge\" type=\"prismatic\">"},
        {"<axis xyz=\"0 -1 0\"/>", "<axis xyz=\"0 -1 0\"/>\n    " + kLimit}},
       {"joint 'hinge': type prismatic"}},
      {"slider along y", {{"<axis xyz=\"1 0 0\"/>", "<axis xyz=\"0 1 0\"/>"}}, {"joint 'slider': axis", "+x"}},
      {"slider along -x", {{"<axis xyz=\"1 0 0\"/>", "<axis xyz=\"-1 0 0\"/>"}}, {"joint 'slider': axis"}},
      {"slider zero axis", {{"<axis xyz=\"1 0 0\"/>", "<axis xyz=\"0 0 0\"/>"}}, {"joint 'slider': <axis>"}},
      {"hinge along the rail", {{"<axis xyz=\"0 -1 0\"/>", "<axis xyz=\"1 0 0\"/>"}}, {"joint 'hinge': axis"}},
      {"hinge vertical", {{"<axis xyz=\"0 -1 0\"/>", "<axis xyz=\"0 0 1\"/>"}}, {"joint 'hinge': axis"}},
      {"hinge from the rail",
       {{"<parent link=\"cart\"/>", "<parent link=\"rail\"/>"}},
       {"joint 'hinge': parent link 'rail', expected 'cart'"}},
      {"negative cart mass", {{"<mass value=\"1.0\"/>", "<mass value=\"-1.0\"/>"}}, {"link 'cart': <mass>"}},
      {"zero pole mass", {{"<mass value=\"0.1\"/>", "<mass value=\"0\"/>"}}, {"link 'pole': <mass>"}},
      {"lower > upper",
       {{"lower=\"-2.4\" upper=\"2.4\"", "lower=\"2.4\" upper=\"-2.4\""}},
       {"joint 'slider': <limit> lower"}},
      {"lower == upper",
       {{"lower=\"-2.4\" upper=\"2.4\"", "lower=\"1\" upper=\"1\""}},
       {"joint 'slider': <limit> lower"}},
      {"zero effort", {{"effort=\"10\"", "effort=\"0\""}}, {"joint 'slider': <limit> effort"}},
      {"negative effort", {{"effort=\"10\"", "effort=\"-10\""}}, {"joint 'slider': <limit> effort"}},
      {"pole mass at the hinge",
       {{"<origin xyz=\"0 0 -0.5\"", "<origin xyz=\"0 0 0\""}},
       {"link 'pole'", "hinge axis"}},
      {"pole mass on the hinge axis",
       {{"<origin xyz=\"0 0 -0.5\"", "<origin xyz=\"0 -0.5 0\""}},
       {"link 'pole'", "hinge axis"}},
  };
  for (const BrokenCase& c : cases) {
    SCOPED_TRACE(c.what);
    expect_cartpole_rejected(edited(base, c.edits), c.expect);
  }
}

// The rail may sit below fixed joints: their rotations are composed up to the root.
const std::string kMount =
    "  <link name=\"world\"/>\n"
    "  <joint name=\"mount\" type=\"fixed\">\n"
    "    <parent link=\"world\"/>\n"
    "    <child link=\"rail\"/>\n"
    "    <origin xyz=\"0.3 0 1\" rpy=\"0 0 1.5707963267948966\"/>\n"
    "  </joint>\n";

TEST(UrdfCartPole, FixedJointsAboveTheRailAreComposed) {
  const std::string base = read_text(kCartPoleFile);
  const Edit mount{"  <joint name=\"slider\"", kMount + "  <joint name=\"slider\""};
  // Rail frame turned by +90 deg about z: its -y is the root's +x and its +x the root's
  // +y (to cos(pi/2) ~ 6e-17, far inside the 1e-9 tolerance).
  const std::string turned = edited(base, {mount,
                                           {"<axis xyz=\"0 -1 0\"/>", "<axis xyz=\"HINGE\"/>"},
                                           {"<axis xyz=\"1 0 0\"/>", "<axis xyz=\"0 -1 0\"/>"},
                                           {"<axis xyz=\"HINGE\"/>", "<axis xyz=\"1 0 0\"/>"}});
  CartPole<double> m;
  CartPoleLimits<double> l;
  UrdfError err;
  ASSERT_EQ(rtoc::ext::load_cartpole_from_string(turned.c_str(), m, l, &err), Status::Success) << err.message;
  // Exact: rotations do not enter the values read (the pole's offset is along the
  // hinge frame's z, perpendicular to its axis (1, 0, 0) exactly).
  EXPECT_EQ(m.pole_length, 0.5);
  EXPECT_EQ(l.rail_upper, 2.4);
  // Without the axis change, the turned rail runs along the root's y.
  expect_cartpole_rejected(edited(base, {mount}), {"joint 'slider': axis"});
  // A moving joint above the rail leaves gravity's direction unknown.
  expect_cartpole_rejected(
      edited(base, {mount, {"<joint name=\"mount\" type=\"fixed\">", "<joint name=\"mount\" type=\"continuous\">"}}),
      {"joint 'mount' (continuous) between the root link and 'rail' must be fixed"});
}

TEST(UrdfCartPole, RevoluteHingeAndAxisSignsAreAccepted) {
  const std::string base = read_text(kCartPoleFile);
  for (const char* axis : {"0 -1 0", "0 1 0", "0 2.5 0"}) {
    SCOPED_TRACE(axis);
    const std::string xml =
        edited(base, {{"<joint name=\"hinge\" type=\"continuous\">", "<joint name=\"hinge\" type=\"revolute\">"},
                      {"<axis xyz=\"0 -1 0\"/>", std::string("<axis xyz=\"") + axis + "\"/>\n    " + kLimit}});
    CartPole<double> m;
    CartPoleLimits<double> l;
    UrdfError err;
    ASSERT_EQ(rtoc::ext::load_cartpole_from_string(xml.c_str(), m, l, &err), Status::Success) << err.message;
    // Exact: (0, 0, -0.5) has no component along any of these (normalised) axes.
    EXPECT_EQ(m.pole_length, 0.5);
  }
}

TEST(UrdfCartPole, PoleLengthIsTheDistanceFromTheHingeAxis) {
  // A point mass at (0.3, 0.2, -0.4) in the hinge frame swings about the y axis at
  // radius |(0.3, -0.4)| = 0.5; its 0.2 along the axis does not enter the planar model.
  // Tolerance 1e-16 (half an ulp of 0.5 is 5.6e-17): the projection and the norm each
  // round once or twice.
  const std::string xml =
      edited(read_text(kCartPoleFile), {{"<origin xyz=\"0 0 -0.5\"", "<origin xyz=\"0.3 0.2 -0.4\""}});
  CartPole<double> m;
  CartPoleLimits<double> l;
  UrdfError err;
  ASSERT_EQ(rtoc::ext::load_cartpole_from_string(xml.c_str(), m, l, &err), Status::Success) << err.message;
  EXPECT_NEAR(m.pole_length, 0.5, 1e-16);
}

TEST(UrdfCartPole, MalformedDocumentsAndFilesAreRejected) {
  const std::string base = read_text(kCartPoleFile);
  expect_cartpole_rejected(base.substr(0, base.size() / 2), {"not a URDF", "urdfdom"});
  expect_cartpole_rejected("hello", {"not a URDF", "urdfdom"});
  expect_cartpole_rejected("", {"not a URDF", "urdfdom"});
  expect_cartpole_rejected("<robot name=\"empty\"/>", {"not a URDF", "urdfdom"});

  CartPole<double> m = cartpole_sentinel();
  CartPoleLimits<double> l = limits_sentinel();
  UrdfError err;
  const std::string missing = RTOC_EXAMPLES_DIR "/cartpole/no_such_file.urdf";
  EXPECT_EQ(rtoc::ext::load_cartpole(missing.c_str(), m, l, &err), Status::InvalidInput);
  expect_message(err, {"not a URDF or file not found", "no_such_file.urdf", "does not exist"});
  expect_untouched(m, l);
  EXPECT_EQ(rtoc::ext::load_cartpole(static_cast<const char*>(nullptr), m, l, &err), Status::InvalidInput);
  expect_message(err, {"null URDF path"});
  EXPECT_EQ(rtoc::ext::load_cartpole_from_string(static_cast<const char*>(nullptr), m, l, &err), Status::InvalidInput);
  expect_message(err, {"null URDF string"});
  expect_untouched(m, l);
}

// ---------------------------------------------------------------- quadrotor variants

const std::string kBaseInertial =
    "    <inertial>\n"
    "      <origin xyz=\"0 0 0\" rpy=\"0 0 0\"/>\n"
    "      <mass value=\"1.5\"/>\n"
    "      <inertia ixx=\"0.029\" ixy=\"0\" ixz=\"0\" iyy=\"0.029\" iyz=\"0\" izz=\"0.055\"/>\n"
    "    </inertial>\n";
const std::string kBaseOrigin = "<origin xyz=\"0 0 0\" rpy=\"0 0 0\"/>\n      <mass value=\"1.5\"/>";

TEST(UrdfQuadrotor, EachMissingOrBrokenElementIsNamed) {
  const std::string base = read_text(kQuadFile);
  const std::vector<BrokenCase> cases = {
      {"base_link renamed",
       {{"<link name=\"base_link\">", "<link name=\"body\">"},
        {"<parent link=\"base_link\"/>", "<parent link=\"body\"/>", 4}},
       {"no link 'base_link'"}},
      {"base inertial removed", {{kBaseInertial, ""}}, {"link 'base_link': no <inertial>"}},
      {"inertia tensor removed",
       {{"\n      <inertia ixx=\"0.029\" ixy=\"0\" ixz=\"0\" iyy=\"0.029\" iyz=\"0\" izz=\"0.055\"/>", ""}},
       {"urdfdom", "Link [base_link]"}},
      {"rotor3 renamed", {{"<joint name=\"rotor3\"", "<joint name=\"rotor5\""}}, {"no joint 'rotor3'"}},
      {"rotor4 arm longer", {{"xyz=\"0 0.175 0\"", "xyz=\"0 0.18 0\""}}, {"joint 'rotor4': arm"}},
      // 1e-9 relative is 1.75e-10 m: 1e-9 m more is out.
      {"rotor2 arm 1e-9 m longer", {{"xyz=\"0 -0.175 0\"", "xyz=\"0 -0.175000001 0\""}}, {"joint 'rotor2': arm"}},
      {"rotor2 off its axis", {{"xyz=\"0 -0.175 0\"", "xyz=\"0.001 -0.175 0\""}}, {"joint 'rotor2'", "-y axis"}},
      {"rotors 1 and 3 swapped",
       {{"xyz=\"-0.175 0 0\"", "xyz=\"TMP\""},
        {"xyz=\"0.175 0 0\"", "xyz=\"-0.175 0 0\""},
        {"xyz=\"TMP\"", "xyz=\"0.175 0 0\""}},
       {"joint 'rotor1'", "-x axis"}},
      // The arms are measured from the centre of mass, not from the link origin.
      {"centre of mass off the rotor cross",
       {{kBaseOrigin, "<origin xyz=\"0.01 0 0\" rpy=\"0 0 0\"/>\n      <mass value=\"1.5\"/>"}},
       {"joint 'rotor2'", "-y axis"}},
      {"product of inertia", {{"ixy=\"0\"", "ixy=\"0.001\""}}, {"link 'base_link': products of inertia"}},
      {"principal axes turned",
       {{kBaseOrigin, "<origin xyz=\"0 0 0\" rpy=\"0 0 0.7853981633974483\"/>\n      <mass value=\"1.5\"/>"},
        {"iyy=\"0.029\"", "iyy=\"0.02\""}},
       {"link 'base_link': products of inertia"}},
      {"negative mass", {{"<mass value=\"1.5\"/>", "<mass value=\"-1.5\"/>"}}, {"link 'base_link': <mass>"}},
      {"zero izz", {{"izz=\"0.055\"", "izz=\"0\""}}, {"link 'base_link': inertia diagonal"}},
      {"triangle inequality", {{"izz=\"0.055\"", "izz=\"0.1\""}}, {"link 'base_link'", "triangle inequality"}},
      {"rotor2 floating",
       {{"<joint name=\"rotor2\" type=\"fixed\">", "<joint name=\"rotor2\" type=\"floating\">"}},
       {"joint 'rotor2': type floating"}},
      {"rotor1 on rotor2",
       {{"<joint name=\"rotor1\" type=\"fixed\">\n    <parent link=\"base_link\"/>",
         "<joint name=\"rotor1\" type=\"fixed\">\n    <parent link=\"rotor2_link\"/>"}},
       {"joint 'rotor1': parent link 'rotor2_link', expected 'base_link'"}},
  };
  for (const BrokenCase& c : cases) {
    SCOPED_TRACE(c.what);
    expect_quad_rejected(edited(base, c.edits), c.expect);
  }
  expect_quad_rejected(base.substr(0, base.size() / 2), {"not a URDF", "urdfdom"});
  Quad<double> m = quad_sentinel();
  UrdfError err;
  EXPECT_EQ(rtoc::ext::load_quadrotor(RTOC_EXAMPLES_DIR "/quadrotor/no_such_file.urdf", m, &err), Status::InvalidInput);
  expect_message(err, {"no_such_file.urdf", "does not exist"});
  expect_untouched(m);
}

TEST(UrdfQuadrotor, TolerancesAcceptRoundingAndRotatedInertialFrames) {
  const std::string base = read_text(kQuadFile);
  Quad<double> m;
  UrdfError err;
  // ixy = 1e-15 is 1.8e-14 of izz, below the 1e-12 tolerance: accepted, diagonal exact.
  std::string xml = edited(base, {{"ixy=\"0\"", "ixy=\"1e-15\""}});
  ASSERT_EQ(rtoc::ext::load_quadrotor_from_string(xml.c_str(), m, &err), Status::Success) << err.message;
  EXPECT_EQ(m.inertia, Quad<double>().inertia);
  // An arm 1e-11 m (6e-11 relative) longer is within the 1e-9 tolerance; the arm is the
  // mean of the four, within 1e-11 / 4 of 0.175 (checked to 3e-12).
  xml = edited(base, {{"xyz=\"0 0.175 0\"", "xyz=\"0 0.17500000001 0\""}});
  ASSERT_EQ(rtoc::ext::load_quadrotor_from_string(xml.c_str(), m, &err), Status::Success) << err.message;
  EXPECT_NEAR(m.arm_length, 0.175, 3e-12);
  // diag(a, a, c) turned by 45 deg about z is diag(a, a, c) again: the rotation is undone
  // to rounding, a few ulps of the entries (1e-15 relative).
  xml = edited(base,
               {{kBaseOrigin, "<origin xyz=\"0 0 0\" rpy=\"0 0 0.7853981633974483\"/>\n      <mass value=\"1.5\"/>"}});
  ASSERT_EQ(rtoc::ext::load_quadrotor_from_string(xml.c_str(), m, &err), Status::Success) << err.message;
  EXPECT_LT((m.inertia - Quad<double>().inertia).cwiseAbs().maxCoeff(), 1e-15 * 0.055);
  // Rotor heights do not enter the moments: raised rotors give the same arm (exact).
  xml = edited(base, {{"xyz=\"-0.175 0 0\"", "xyz=\"-0.175 0 0.04\""}, {"xyz=\"0 0.175 0\"", "xyz=\"0 0.175 -0.02\""}});
  ASSERT_EQ(rtoc::ext::load_quadrotor_from_string(xml.c_str(), m, &err), Status::Success) << err.message;
  EXPECT_EQ(m.arm_length, 0.175);
  // Spinning rotor joints are accepted like fixed ones.
  xml = edited(base, {{"<joint name=\"rotor3\" type=\"fixed\">", "<joint name=\"rotor3\" type=\"continuous\">"}});
  ASSERT_EQ(rtoc::ext::load_quadrotor_from_string(xml.c_str(), m, &err), Status::Success) << err.message;
}

// ---------------------------------------------------------------- console_bridge

TEST(UrdfLoader, RestoresConsoleBridgeAndSeesErrorsWhenSilenced) {
  console_bridge::OutputHandler* const before = console_bridge::getOutputHandler();
  const console_bridge::LogLevel level = console_bridge::getLogLevel();
  console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_NONE);
  CartPole<double> m = cartpole_sentinel();
  CartPoleLimits<double> l = limits_sentinel();
  UrdfError err;
  EXPECT_EQ(rtoc::ext::load_cartpole_from_string("<robot name=\"x\"><link", m, l, &err), Status::InvalidInput);
  expect_message(err, {"not a URDF", "urdfdom: "});
  EXPECT_EQ(std::string(err.message).find("no reason given"), std::string::npos) << err.message;
  EXPECT_EQ(console_bridge::getOutputHandler(), before);
  EXPECT_EQ(console_bridge::getLogLevel(), console_bridge::CONSOLE_BRIDGE_LOG_NONE);
  // restorePreviousOutputHandler() must not bring back the (destroyed) capture.
  console_bridge::restorePreviousOutputHandler();
  EXPECT_EQ(console_bridge::getOutputHandler(), before);
  console_bridge::setLogLevel(level);
}

}  // namespace
