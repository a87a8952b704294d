<!-- The reference two-link planar arm of urdf/two_link_planar.urdf, in MJCF (MuJoCo's format).
     Same joints, limits, masses, centres of mass and inertias (urdf/README.md gives each value's source);
     tests/test_description.py checks that Pinocchio builds the same M(q), bias and end-effector Jacobian
     from both files. Joint axes along z: the arm moves in the x-y plane. -->
<mujoco model="two_link_planar">
  <compiler angle="radian" autolimits="true"/>
  <worldbody>
    <body name="base_link">
      <geom type="box" pos="0 0 -0.03" size="0.06 0.06 0.02" rgba="0.35 0.35 0.38 1" contype="0" conaffinity="0"/>
      <body name="link1" pos="0 0 0">
        <joint name="joint1" type="hinge" axis="0 0 1" range="-3.14159265 3.14159265" actuatorfrcrange="-1000 1000"/>
        <!-- uniform rod: l1 = 0.5 m, m1 = 10 kg, COM at mid-length -->
        <inertial pos="0.25 0 0" mass="10.0" diaginertia="0.002 0.20833333333333334 0.20833333333333334"/>
        <geom type="cylinder" fromto="0 0 0 0.5 0 0" size="0.02" rgba="0.20 0.45 0.80 1" contype="0" conaffinity="0"/>
        <body name="link2" pos="0.5 0 0">
          <joint name="joint2" type="hinge" axis="0 0 1" range="-3.14159265 3.14159265" actuatorfrcrange="-1000 1000"/>
          <inertial pos="0.25 0 0" mass="10.0" diaginertia="0.002 0.20833333333333334 0.20833333333333334"/>
          <geom type="cylinder" fromto="0 0 0 0.5 0 0" size="0.02" rgba="0.90 0.50 0.15 1" contype="0" conaffinity="0"/>
          <body name="ee" pos="0.5 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
