<!--
  hopper.xml: the one-legged planar hopper of dsf's `hopper` environment
  (DESIGN.md §4.2).

  Follows Gymnasium's Hopper v4 model (gymnasium/envs/mujoco/assets/hopper.xml,
  itself from OpenAI Gym): the same capsules (torso, thigh, leg, foot) with
  Gymnasium's fromto end points and radii, the same joints (rootx slide along
  x, rootz slide along z with ref 1.25, rooty hinge about y; thigh, leg and
  foot hinges with ranges [-150, 0], [-150, 0], [-45, 45] degrees), joint
  armature 1 and damping 1 (0 on the root joints), friction 0.9 (foot 2.0),
  the same contact softness, three gear-200 motors with ctrlrange [-1, 1],
  RK4 at timestep 0.002 and a floor plane. Gymnasium writes the model in
  global coordinates, which MuJoCo 3 drops; here every joint and geom is
  written in its body's frame at the world position Gymnasium gives it, and
  each body's frame sits at its joint (Gymnasium puts the leg's at z 0.35
  and writes the foot's as pos="0.13/2 0 0.1", which MuJoCo 2.2.2 cannot
  parse), which moves no mass and no joint: on MuJoCo 2.2.2 the two files
  give the same masses, inertias and trajectories (hopper_test.cc checks
  it, with the foot's frame at x 0.065). Visual assets (textures,
  materials, camera, light) are left out: they do not change the dynamics.

  qpos = (rootx, rootz, rooty, thigh, leg, foot); rootz's ref makes qpos[1]
  the torso height, 1.25 in this pose.
-->
<mujoco model="hopper">
  <compiler angle="degree" inertiafromgeom="true"/>
  <option integrator="RK4" timestep="0.002"/>
  <default>
    <joint armature="1" damping="1" limited="true"/>
    <geom conaffinity="1" condim="1" contype="1" margin="0.001"
          solimp=".8 .8 .01" solref=".02 1"/>
    <motor ctrllimited="true" ctrlrange="-.4 .4"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" conaffinity="1" condim="3" pos="0 0 0"
          size="20 20 .125"/>
    <!-- world frame: torso centre of the hinge at z = 1.25 -->
    <body name="torso" pos="0 0 1.25">
      <joint name="rootx" type="slide" axis="1 0 0" pos="0 0 0" armature="0"
             damping="0" limited="false" stiffness="0"/>
      <joint name="rootz" type="slide" axis="0 0 1" pos="0 0 0" ref="1.25"
             armature="0" damping="0" limited="false" stiffness="0"/>
      <joint name="rooty" type="hinge" axis="0 1 0" pos="0 0 0" armature="0"
             damping="0" limited="false" stiffness="0"/>
      <!-- world z 1.45 to 1.05 -->
      <geom name="torso_geom" type="capsule" fromto="0 0 0.2 0 0 -0.2"
            size="0.05" friction="0.9"/>
      <!-- world z 1.05 -->
      <body name="thigh" pos="0 0 -0.2">
        <joint name="thigh_joint" type="hinge" axis="0 -1 0" pos="0 0 0"
               range="-150 0"/>
        <!-- world z 1.05 to 0.6 -->
        <geom name="thigh_geom" type="capsule" fromto="0 0 0 0 0 -0.45"
              size="0.05" friction="0.9"/>
        <!-- world z 0.6 -->
        <body name="leg" pos="0 0 -0.45">
          <joint name="leg_joint" type="hinge" axis="0 -1 0" pos="0 0 0"
                 range="-150 0"/>
          <!-- world z 0.6 to 0.1 -->
          <geom name="leg_geom" type="capsule" fromto="0 0 0 0 0 -0.5"
                size="0.04" friction="0.9"/>
          <!-- world z 0.1; the foot joint sits at the bottom of the leg -->
          <body name="foot" pos="0 0 -0.5">
            <joint name="foot_joint" type="hinge" axis="0 -1 0" pos="0 0 0"
                   range="-45 45"/>
            <!-- world x -0.13 to 0.26 at z 0.1 -->
            <geom name="foot_geom" type="capsule" fromto="-0.13 0 0 0.26 0 0"
                  size="0.06" friction="2.0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="thigh_motor" joint="thigh_joint" gear="200" ctrllimited="true"
           ctrlrange="-1 1"/>
    <motor name="leg_motor" joint="leg_joint" gear="200" ctrllimited="true"
           ctrlrange="-1 1"/>
    <motor name="foot_motor" joint="foot_joint" gear="200" ctrllimited="true"
           ctrlrange="-1 1"/>
  </actuator>
</mujoco>
