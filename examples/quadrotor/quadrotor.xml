<!--
  Quadrotor matching rtoc::models::Quadrotor<double> defaults (include/rtoc/models/quadrotor.hpp)
  and the map rtoc::ext::QuadrotorMap (include/rtoc/ext/mujoco.hpp, docs/ext_mujoco.md).

  One rigid body on a free joint "root": qpos = [p (world), q = (w, x, y, z) body->world],
  qvel = [v (world frame, velocity of the body origin), omega (body frame)]. The centre of
  mass is at the body origin, so v is the centre-of-mass velocity rtoc uses.
  m = 1.5 kg, J = diag(0.029, 0.029, 0.055) kg m^2, g = 9.81 m/s^2, arm L = 0.175 m,
  yaw coefficient c = k_m / k_f = 0.01 m.

  Rotors: actuator "thrustI" at site "rotorI" applies the force T_I along the body z axis at
  the site (gear 0 0 1) and the pure torque +-c T_I about body z (gear 0 0 0 0 0 +-c).
  A force (0, 0, T) at r = (r_x, r_y, 0) has moment r x F = (r_y T, -r_x T, 0). rtoc's mixer
      Fz = T1 + T2 + T3 + T4,   Mx = L (T4 - T2),   My = L (T1 - T3),
      Mz = c (-T1 + T2 - T3 + T4)
  therefore puts the rotors at ("+" layout)
      rotor1 (-L, 0, 0)   rotor2 (0, -L, 0)   rotor3 (L, 0, 0)   rotor4 (0, L, 0)
  with yaw torque gear -c on rotors 1 and 3 and +c on rotors 2 and 4.
  Control range [0, 30] N per rotor (about 8x the hover thrust m g / 4 = 3.68 N): thrust
  cannot be negative; rtoc's model has no such limit, so the two agree for 0 <= T <= 30.

  No contacts (contype = conaffinity = 0, contact flag disabled), no damping.
  Visual geoms have no mass: inertiafromgeom="false" makes the <inertial> element the only
  source of mass and inertia.
  Timestep 0.002 s, MuJoCo's default integrator "Euler" (semi-implicit Euler).
-->
<mujoco model="quadrotor">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="0.002" gravity="0 0 -9.81" integrator="Euler">
    <flag contact="disable"/>
  </option>
  <default>
    <geom contype="0" conaffinity="0"/>
    <site size="0.01"/>
  </default>
  <worldbody>
    <light pos="0 -3 3" dir="0 1 -1"/>
    <body name="quadrotor" pos="0 0 0">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="1.5" diaginertia="0.029 0.029 0.055"/>
      <geom name="hub" type="box" size="0.05 0.05 0.02" rgba="0.3 0.3 0.3 1"/>
      <geom name="arm_x" type="capsule" fromto="-0.175 0 0 0.175 0 0" size="0.008" rgba="0.5 0.5 0.5 1"/>
      <geom name="arm_y" type="capsule" fromto="0 -0.175 0 0 0.175 0" size="0.008" rgba="0.5 0.5 0.5 1"/>
      <geom name="prop1" type="cylinder" pos="-0.175 0 0.01" size="0.06 0.003" rgba="0.8 0.2 0.2 0.6"/>
      <geom name="prop2" type="cylinder" pos="0 -0.175 0.01" size="0.06 0.003" rgba="0.2 0.8 0.2 0.6"/>
      <geom name="prop3" type="cylinder" pos="0.175 0 0.01" size="0.06 0.003" rgba="0.8 0.2 0.2 0.6"/>
      <geom name="prop4" type="cylinder" pos="0 0.175 0.01" size="0.06 0.003" rgba="0.2 0.8 0.2 0.6"/>
      <site name="rotor1" pos="-0.175 0 0"/>
      <site name="rotor2" pos="0 -0.175 0"/>
      <site name="rotor3" pos="0.175 0 0"/>
      <site name="rotor4" pos="0 0.175 0"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="thrust1" site="rotor1" gear="0 0 1 0 0 -0.01" ctrllimited="true" ctrlrange="0 30"/>
    <motor name="thrust2" site="rotor2" gear="0 0 1 0 0 0.01" ctrllimited="true" ctrlrange="0 30"/>
    <motor name="thrust3" site="rotor3" gear="0 0 1 0 0 -0.01" ctrllimited="true" ctrlrange="0 30"/>
    <motor name="thrust4" site="rotor4" gear="0 0 1 0 0 0.01" ctrllimited="true" ctrlrange="0 30"/>
  </actuator>
</mujoco>
