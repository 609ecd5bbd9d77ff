<?xml version="1.0"?>
<!--
  Quadrotor of rtoc::models::Quadrotor<double> (include/rtoc/models/quadrotor.hpp), read
  by rtoc::ext::load_quadrotor (include/rtoc/ext/urdf.hpp, docs/ext_urdf.md).

  What the loader reads (and nothing else):
  - link "base_link": <mass> = m = 1.5 kg and the inertia J = diag(0.029, 0.029, 0.055)
                      kg m^2 about the centre of mass (<inertial><origin>, the link
                      origin here); products of inertia must be zero (the model uses diag(J));
  - joints "rotor1".."rotor4" (fixed, children of base_link): their origins give the arm
                      L = 0.175 m in the "+" layout of rtoc's mixer. A thrust T along body
                      z at r has moment r x (0, 0, T) = (r_y T, -r_x T, 0); the mixer rows
                      Mx = L (-T2 + T4), My = L (T1 - T3) put
                      rotor1 at (-L, 0), rotor2 at (0, -L), rotor3 at (L, 0), rotor4 at (0, L).
  Not read: the yaw coefficient c = k_m / k_f (URDF has no field; the model keeps its
  0.01 m, spin directions: rotors 1 and 3 give -c T, rotors 2 and 4 +c T about body z),
  gravity (the model's 9.81 m/s^2 along -z), the rotor links (massless here) and the
  visual geometry.
-->
<robot name="quadrotor">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.029" ixy="0" ixz="0" iyy="0.029" iyz="0" izz="0.055"/>
    </inertial>
    <visual>
      <geometry>
        <box size="0.1 0.1 0.04"/>
      </geometry>
    </visual>
  </link>

  <joint name="rotor1" type="fixed">
    <parent link="base_link"/>
    <child link="rotor1_link"/>
    <origin xyz="-0.175 0 0" rpy="0 0 0"/>
  </joint>
  <link name="rotor1_link">
    <visual>
      <geometry>
        <cylinder radius="0.06" length="0.006"/>
      </geometry>
    </visual>
  </link>

  <joint name="rotor2" type="fixed">
    <parent link="base_link"/>
    <child link="rotor2_link"/>
    <origin xyz="0 -0.175 0" rpy="0 0 0"/>
  </joint>
  <link name="rotor2_link">
    <visual>
      <geometry>
        <cylinder radius="0.06" length="0.006"/>
      </geometry>
    </visual>
  </link>

  <joint name="rotor3" type="fixed">
    <parent link="base_link"/>
    <child link="rotor3_link"/>
    <origin xyz="0.175 0 0" rpy="0 0 0"/>
  </joint>
  <link name="rotor3_link">
    <visual>
      <geometry>
        <cylinder radius="0.06" length="0.006"/>
      </geometry>
    </visual>
  </link>

  <joint name="rotor4" type="fixed">
    <parent link="base_link"/>
    <child link="rotor4_link"/>
    <origin xyz="0 0.175 0" rpy="0 0 0"/>
  </joint>
  <link name="rotor4_link">
    <visual>
      <geometry>
        <cylinder radius="0.06" length="0.006"/>
      </geometry>
    </visual>
  </link>
</robot>
