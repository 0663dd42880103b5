<!--
  Reacher for dsf (DESIGN.md §4.2). Follows Gymnasium's reacher.xml
  (gymnasium/envs/mujoco/assets/reacher.xml, as used by MO-Gymnasium's
  mo-reacher): a planar 2-link arm on hinges about z, link 0 of length 0.1,
  link 1 drawn 0.1 long with the fingertip 0.11 along it, capsule radius 0.01,
  fingertip sphere radius 0.01, joint damping 1 and armature 1, joint0
  unlimited, joint1 limited to ±3.0 rad, two motors with gear 200 and control
  range [-1, 1], timestep 0.01 with the RK4 integrator. Nothing collides
  (contype 0), as in Gymnasium.

  Gymnasium's movable target body (two slide joints) is left out: the four
  targets of the φ features are the fixed points (±0.14, 0) and (0, ±0.14),
  drawn here as sites only. So nq = nv = nu = 2, qpos = (θ0, θ1).
-->
<mujoco model="reacher">
  <compiler angle="radian" inertiafromgeom="true"/>
  <default>
    <joint armature="1" damping="1" limited="true"/>
    <geom contype="0" conaffinity="0" friction="1 0.1 0.1" rgba="0.7 0.7 0 1"/>
  </default>
  <option gravity="0 0 -9.81" integrator="RK4" timestep="0.01"/>
  <worldbody>
    <!-- arena -->
    <geom name="ground" pos="0 0 0" rgba="0.9 0.9 0.9 1" size="1 1 10" type="plane"/>
    <geom name="sideS" fromto="-.3 -.3 .01 .3 -.3 .01" rgba="0.9 0.4 0.6 1" size=".02" type="capsule"/>
    <geom name="sideE" fromto=" .3 -.3 .01 .3  .3 .01" rgba="0.9 0.4 0.6 1" size=".02" type="capsule"/>
    <geom name="sideN" fromto="-.3  .3 .01 .3  .3 .01" rgba="0.9 0.4 0.6 1" size=".02" type="capsule"/>
    <geom name="sideW" fromto="-.3 -.3 .01 -.3 .3 .01" rgba="0.9 0.4 0.6 1" size=".02" type="capsule"/>
    <!-- arm -->
    <geom name="root" fromto="0 0 0 0 0 0.02" rgba="0.9 0.4 0.6 1" size=".011" type="cylinder"/>
    <body name="body0" pos="0 0 .01">
      <geom name="link0" fromto="0 0 0 0.1 0 0" rgba="0.0 0.4 0.6 1" size=".01" type="capsule"/>
      <joint name="joint0" axis="0 0 1" limited="false" pos="0 0 0" type="hinge"/>
      <body name="body1" pos="0.1 0 0">
        <joint name="joint1" axis="0 0 1" limited="true" pos="0 0 0" range="-3.0 3.0" type="hinge"/>
        <geom name="link1" fromto="0 0 0 0.1 0 0" rgba="0.0 0.4 0.6 1" size=".01" type="capsule"/>
        <body name="fingertip" pos="0.11 0 0">
          <geom name="fingertip" pos="0 0 0" rgba="0.0 0.8 0.6 1" size=".01" type="sphere"/>
          <site name="fingertip" pos="0 0 0" size=".005"/>
        </body>
      </body>
    </body>
    <!-- the four fixed targets of φ, in the order of the features -->
    <site name="target0" pos=" .14 0 .01" rgba="0.9 0.2 0.2 1" size=".009"/>
    <site name="target1" pos="-.14 0 .01" rgba="0.9 0.2 0.2 1" size=".009"/>
    <site name="target2" pos="0  .14 .01" rgba="0.9 0.2 0.2 1" size=".009"/>
    <site name="target3" pos="0 -.14 .01" rgba="0.9 0.2 0.2 1" size=".009"/>
  </worldbody>
  <actuator>
    <motor ctrllimited="true" ctrlrange="-1.0 1.0" gear="200.0" joint="joint0"/>
    <motor ctrllimited="true" ctrlrange="-1.0 1.0" gear="200.0" joint="joint1"/>
  </actuator>
</mujoco>
