<?xml version="1.0"?>
<!--
  Cart-pole of rtoc::models::CartPole<double> (include/rtoc/models/cartpole.hpp) with its
  rail and actuator limits, read by rtoc::ext::load_cartpole (include/rtoc/ext/urdf.hpp,
  docs/ext_urdf.md).

  What the loader reads (and nothing else):
  - link "cart":   <mass> = m_c = 1.0 kg;
  - link "pole":   <mass> = m_p = 0.1 kg, a point mass at <inertial><origin> (0, 0, -0.5),
                   i.e. l = 0.5 m from the axis of joint "hinge";
  - joint "slider" (prismatic, axis +x of the root link "rail"): <limit> lower/upper =
                   rail limits -2.4 / 2.4 m of the cart position p, effort = |u| <= 10 N.
  Not read: the velocity limit (urdfdom requires one; 10 m/s here), the rotational
  inertia (zero: the cart only translates and the pole is a point mass on a massless rod),
  the visual geometry, and gravity (URDF has none; the model's 9.81 m/s^2 along -z).

  Angles: with the point mass straight below the hinge at joint angle 0 and the hinge axis
  (0, -1, 0), rotating (0, 0, -l) by the joint angle q gives (l sin q, 0, -l cos q), so q
  equals rtoc's theta (0 hanging down, pi upright), and p is the slider's joint position.
-->
<robot name="cartpole">
  <link name="rail">
    <visual>
      <geometry>
        <box size="4.8 0.02 0.02"/>
      </geometry>
    </visual>
  </link>

  <joint name="slider" type="prismatic">
    <parent link="rail"/>
    <child link="cart"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.4" upper="2.4" effort="10" velocity="10"/>
  </joint>

  <link name="cart">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <geometry>
        <box size="0.2 0.1 0.1"/>
      </geometry>
    </visual>
  </link>

  <joint name="hinge" type="continuous">
    <parent link="cart"/>
    <child link="pole"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>

  <link name="pole">
    <inertial>
      <origin xyz="0 0 -0.5" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.25" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.01" length="0.5"/>
      </geometry>
    </visual>
  </link>
</robot>
