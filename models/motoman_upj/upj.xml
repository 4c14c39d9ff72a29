<!--
  MOTOMAN-UPJ-like 6-DOF industrial arm (Yaskawa, 3 kg payload class) for psmc-sim.

  Every number below is derived, with its source, in README.md beside this file.
  Units: SI, angles in radians (compiler angle="radian"), so joint ranges and keyframes
  are both in rad.

  Conventions (README "Zero pose and signs"):
    x forward, z up, base at the origin. All body frames are parallel to the world
    frame in the zero pose. S: +z. L: +y, L = 0 lower arm horizontal forward, L < 0
    raises it. U: +y, U = 0 forearm perpendicular to the lower arm ("down-forward"),
    U > 0 lowers it. R: roll about the forearm (outward, -z in the zero pose).
    B: wrist pitch +y. T: flange roll (outward, -z in the zero pose).

  Actuators: <motor> with gear = reduction ratio, so ctrl is MOTOR torque [N m] and
  the joint torque is gear * ctrl; ctrlrange = +-(joint torque limit)/gear.

  Collision: arm geoms contype=1 conaffinity=0, world geoms (scene.xml) contype=0
  conaffinity=1, so the arm hits the world but never itself.
-->
<mujoco model="motoman_upj">
  <compiler angle="radian" autolimits="true"/>

  <!-- Constraint solver PGS, not the default Newton: on this arm (six joints, six friction rows,
       few contacts) it gives the same verdicts, holds and breaks away as Newton does, and a
       chattering controller (ideal SMC) costs 1.4x a bare step instead of 2.7x. README step 15. -->
  <option timestep="0.001" integrator="implicitfast" solver="PGS"/>

  <default>
    <default class="upj">
      <!-- Near-hard dry friction: the frictionloss row becomes a true breakaway (creep
           < 1e-3 deg in 2 s below it; MuJoCo's default soft row creeps up to 6 deg).
           timeconst 0.002 s = 2 x timestep, MuJoCo's floor (refsafe): keep it so if the
           timestep changes. README step 9. -->
      <joint type="hinge" limited="true"
             solreffriction="0.002 1" solimpfriction="0.9999 0.9999 0.001 0.5 2"/>
      <geom contype="1" conaffinity="0" condim="3" material="upj_white"/>
      <motor ctrllimited="true"/>
      <site size="0.01" rgba="1 0.4 0 1" group="3"/>
    </default>
  </default>

  <asset>
    <material name="upj_white" rgba="0.92 0.92 0.90 1"/>
    <material name="upj_blue" rgba="0.10 0.30 0.65 1"/>
    <material name="upj_grey" rgba="0.35 0.35 0.38 1"/>
  </asset>

  <worldbody>
    <body name="base" childclass="upj">
      <!-- Fixed base: S-axis motor and cabling; 12.5 kg solid cylinder r 0.10 h 0.14. -->
      <inertial pos="0 0 0.07" mass="12.5" diaginertia="0.05167 0.05167 0.0625"/>
      <geom name="base" type="cylinder" fromto="0 0 0 0 0 0.14" size="0.10" material="upj_grey"/>

      <body name="S_link" pos="0 0 0.14">
        <!-- Turret with the L drive: 6.5 kg solid cylinder r 0.085 h 0.16. -->
        <inertial pos="0 0 0.08" mass="6.5" diaginertia="0.02561 0.02561 0.02348"/>
        <!-- S: SGMP-02 + CSF-25 class, N 100. Limit 186 N m (gear momentary peak). -->
        <joint name="S" axis="0 0 1" range="-2.9671 2.9671"
               armature="0.745" damping="4.5" frictionloss="10.6"/>
        <geom name="S_turret" type="cylinder" fromto="0 0 0 0 0 0.16" size="0.085"/>
        <geom name="S_shoulder" type="cylinder" fromto="0 -0.07 0.16 0 0.07 0.16" size="0.06"
              material="upj_blue"/>

        <body name="L_link" pos="0 0 0.16">
          <!-- Lower arm: 3.0 kg solid box 0.32 x 0.09 x 0.07 centred between the L and U axes. -->
          <inertial pos="0.13 0 0" mass="3.0" diaginertia="0.00325 0.02683 0.02763"/>
          <!-- L: SGMP-02 + size-20 class, N 192. Limit 147 N m (gear momentary peak).
               Range widened past the real stops for the power-cut sag (README 6b). -->
          <joint name="L" axis="0 1 0" range="-4.0143 1.0472"
                 armature="1.935" damping="9.59" frictionloss="7.0"/>
          <geom name="L_arm" type="box" pos="0.13 0 0" size="0.145 0.045 0.035"/>
          <geom name="L_elbow" type="cylinder" fromto="0.26 -0.055 0 0.26 0.055 0" size="0.05"
                material="upj_blue"/>

          <body name="U_link" pos="0.26 0 0">
            <!-- Elbow housing with the U drive and the R motor behind it:
                 2.8 kg solid box 0.11 x 0.10 x 0.16. -->
            <inertial pos="0 0 -0.02" mass="2.8" diaginertia="0.008307 0.008797 0.005157"/>
            <!-- U: SGMP-01 + CSF-17, N 120. Limit 86 N m (gear momentary peak). -->
            <joint name="U" axis="0 1 0" range="-2.9671 1.9199"
                   armature="0.2981" damping="2.88" frictionloss="3.7"/>
            <geom name="U_housing" type="box" pos="0 0 -0.02" size="0.055 0.05 0.08"/>

            <body name="R_link" pos="0 0 -0.10">
              <!-- Forearm tube with the B and T motors: 1.4 kg solid cylinder r 0.04 h 0.14. -->
              <inertial pos="0 0 -0.07" mass="1.4" diaginertia="0.002847 0.002847 0.00112"/>
              <!-- R: SGMAH-A5A + CSF-14, N 80. Limit 38.2 N m (motor peak x N). -->
              <joint name="R" axis="0 0 -1" range="-3.3161 3.3161"
                     armature="0.0406" damping="0.768" frictionloss="1.8"/>
              <geom name="R_tube" type="cylinder" fromto="0 0 0 0 0 -0.14" size="0.04"/>
              <geom name="R_fork_l" type="box" pos="0 0.04 -0.16" size="0.025 0.008 0.035"
                    material="upj_blue"/>
              <geom name="R_fork_r" type="box" pos="0 -0.04 -0.16" size="0.025 0.008 0.035"
                    material="upj_blue"/>

              <body name="B_link" pos="0 0 -0.17">
                <!-- Wrist pitch body: 0.6 kg solid box 0.06 x 0.07 x 0.08. -->
                <inertial pos="0 0 -0.015" mass="0.6" diaginertia="0.000565 0.0005 0.000425"/>
                <!-- B: SGMAH-A5A + CSF-14, N 80. Limit 38.2 N m (motor peak x N). -->
                <joint name="B" axis="0 1 0" range="-2.1817 2.1817"
                       armature="0.0406" damping="0.768" frictionloss="1.8"/>
                <geom name="B_hub" type="cylinder" fromto="0 -0.03 0 0 0.03 0" size="0.03"/>
                <geom name="B_body" type="box" pos="0 0 -0.03" size="0.025 0.025 0.025"/>

                <body name="T_link" pos="0 0 -0.055">
                  <!-- Tool flange: 0.2 kg solid cylinder r 0.032 h 0.015. -->
                  <inertial pos="0 0 -0.0075" mass="0.2" diaginertia="5.495e-05 5.495e-05 0.0001024"/>
                  <!-- T: SGMAH-A3A + CSF-14, N 80. Limit 22.9 N m (motor peak x N). -->
                  <joint name="T" axis="0 0 -1" range="-6.2832 6.2832"
                         armature="0.0372" damping="0.768" frictionloss="1.8"/>
                  <geom name="T_flange" type="cylinder" fromto="0 0 0 0 0 -0.015" size="0.032"
                        material="upj_grey"/>
                  <site name="flange" pos="0 0 -0.015"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor class="upj" name="S" joint="S" gear="100" ctrlrange="-1.86 1.86"/>
    <motor class="upj" name="L" joint="L" gear="192" ctrlrange="-0.765625 0.765625"/>
    <motor class="upj" name="U" joint="U" gear="120" ctrlrange="-0.71666667 0.71666667"/>
    <motor class="upj" name="R" joint="R" gear="80" ctrlrange="-0.477 0.477"/>
    <motor class="upj" name="B" joint="B" gear="80" ctrlrange="-0.477 0.477"/>
    <motor class="upj" name="T" joint="T" gear="80" ctrlrange="-0.286 0.286"/>
  </actuator>


  <!-- Paper Fig. 7 configurations (joints 1-3; wrist at 0), qpos in rad. home = A. -->
  <keyframe>
    <key name="home" qpos="0 -1.2217304764 0 0 0 0"/>
    <key name="A" qpos="0 -1.2217304764 0 0 0 0"/>
    <key name="B" qpos="-1.0471975512 -0.698131700798 0.523598775598 0 0 0"/>
    <key name="C" qpos="-0.523598775598 -0.174532925199 -0.523598775598 0 0 0"/>
  </keyframe>
</mujoco>
