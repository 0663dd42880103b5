<!--
  swimmer.xml: the three-link planar swimmer of dsf's `swimmer` environment
  (DESIGN.md §4.2).

  Follows Gymnasium's Swimmer v4 model (gymnasium/envs/mujoco/assets/
  swimmer.xml, itself from OpenAI Gym, after Coulom 2002): three capsules of
  length 1 and radius 0.1 (density 1000) in a viscous medium (density 4000,
  viscosity 0.1), a root of two slides (x, y) and a hinge about z at the
  torso origin, two rotor hinges with range [-100, 100] degrees driven by
  gear-150 motors with ctrlrange [-1, 1], joint armature 0.1, RK4 at
  timestep 0.01, and collision="predefined" with no pairs (nothing
  collides; the swimmer's geoms also have contype = conaffinity = 0).
  Visual assets (textures, materials, camera, light) are left out: they do
  not change the dynamics.

  qpos = (slider1 x, slider2 y, free_body_rot, motor1_rot, motor2_rot);
  (qpos[0], qpos[1]) is the torso origin's position in the plane.
-->
<mujoco model="swimmer">
  <compiler angle="degree" inertiafromgeom="true"/>
  <option collision="predefined" density="4000" integrator="RK4" timestep="0.01" viscosity="0.1"/>
  <default>
    <geom conaffinity="0" condim="3" contype="0"/>
    <joint armature="0.1"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" conaffinity="1" condim="3" pos="0 0 -0.1"
          size="40 40 0.1"/>
    <body name="torso" pos="0 0 0">
      <geom name="torso_geom" type="capsule" fromto="1.5 0 0 0.5 0 0"
            size="0.1" density="1000"/>
      <joint name="slider1" type="slide" axis="1 0 0" pos="0 0 0"/>
      <joint name="slider2" type="slide" axis="0 1 0" pos="0 0 0"/>
      <joint name="free_body_rot" type="hinge" axis="0 0 1" pos="0 0 0"/>
      <body name="mid" pos="0.5 0 0">
        <geom name="mid_geom" type="capsule" fromto="0 0 0 -1 0 0" size="0.1"
              density="1000"/>
        <joint name="motor1_rot" type="hinge" axis="0 0 1" pos="0 0 0"
               limited="true" range="-100 100"/>
        <body name="back" pos="-1 0 0">
          <geom name="back_geom" type="capsule" fromto="0 0 0 -1 0 0"
                size="0.1" density="1000"/>
          <joint name="motor2_rot" type="hinge" axis="0 0 1" pos="0 0 0"
                 limited="true" range="-100 100"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="motor1" joint="motor1_rot" gear="150" ctrllimited="true"
           ctrlrange="-1 1"/>
    <motor name="motor2" joint="motor2_rot" gear="150" ctrllimited="true"
           ctrlrange="-1 1"/>
  </actuator>
</mujoco>
