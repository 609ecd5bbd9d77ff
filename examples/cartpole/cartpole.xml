<!--
  Cart-pole matching rtoc::models::CartPole<double> defaults (include/rtoc/models/cartpole.hpp)
  and the map rtoc::ext::CartPoleMap (include/rtoc/ext/mujoco.hpp, docs/ext_mujoco.md).

  State x = [p, theta, pdot, thetadot] = [qpos(slider), qpos(hinge), qvel(slider), qvel(hinge)].
  - slider: slide joint along world +x, p = cart position [m].
  - hinge:  hinge joint on the cart. The pole's point mass sits at (0, 0, -l) in the pole
    body frame; rotating that point by theta about the axis (0, -1, 0) gives
    (l sin(theta), 0, -l cos(theta)), i.e. theta = 0 hanging down, theta = pi upright and
    the point mass at (p + l sin(theta), -l cos(theta)) in the x-z plane, as in rtoc.
  - force: motor on the slider with gear 1, so ctrl = u is the horizontal force on the cart [N].

  Parameters: m_c = 1.0 kg, m_p = 0.1 kg, l = 0.5 m, g = 9.81 m/s^2.
  The pole is a point mass: its rotational inertia about its centre of mass is set to
  1e-12 kg m^2 on each axis (MuJoCo's compiler rejects zero inertia on a moving body).
  The hinge inertia is then m_p l^2 + 1e-12 = 0.025 + 1e-12 kg m^2 instead of 0.025, a
  relative error of 4e-11 in the pole's inertia; the joint accelerations differ from rtoc's
  by at most that relative amount (measured largest mismatch in docs/ext_mujoco.md).
  The cart's rotational inertia never enters (the cart only translates).

  No damping, armature or friction loss on the joints, no contacts (contype = conaffinity = 0
  and the contact flag disabled), no joint limits. The control range [-100, 100] N is only a
  guard against runaway inputs: it is ten times the |u| <= 10 N used by the examples and
  tests, and MuJoCo clamps ctrl to it (ctrllimited) only beyond that.
  Visual geoms have no mass: inertiafromgeom="false" makes the <inertial> elements the only
  source of mass and inertia.

  Timestep 0.002 s, MuJoCo's default integrator "Euler" (semi-implicit Euler: velocities
  first, then positions with the new velocities; the implicit joint damping it supports is
  zero here).
-->
<mujoco model="cartpole">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="0.002" gravity="0 0 -9.81" integrator="Euler">
    <flag contact="disable"/>
  </option>
  <default>
    <joint damping="0" armature="0" frictionloss="0" limited="false"/>
    <geom contype="0" conaffinity="0"/>
  </default>
  <worldbody>
    <light pos="0 -3 3" dir="0 1 -1"/>
    <geom name="rail" type="capsule" fromto="-3 0 0 3 0 0" size="0.01" rgba="0.4 0.4 0.4 1"/>
    <body name="cart" pos="0 0 0">
      <joint name="slider" type="slide" axis="1 0 0"/>
      <inertial pos="0 0 0" mass="1.0" diaginertia="0.01 0.01 0.01"/>
      <geom name="cart" type="box" size="0.1 0.05 0.05" rgba="0.2 0.4 0.8 1"/>
      <body name="pole" pos="0 0 0">
        <joint name="hinge" type="hinge" axis="0 -1 0"/>
        <inertial pos="0 0 -0.5" mass="0.1" diaginertia="1e-12 1e-12 1e-12"/>
        <geom name="rod" type="capsule" fromto="0 0 0 0 0 -0.5" size="0.01" rgba="0.8 0.8 0.8 1"/>
        <geom name="bob" type="sphere" pos="0 0 -0.5" size="0.04" rgba="0.8 0.2 0.2 1"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="force" joint="slider" gear="1" ctrllimited="true" ctrlrange="-100 100"/>
  </actuator>
</mujoco>
