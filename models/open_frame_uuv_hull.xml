<!--
  Rigid body and horizontal thrusters of the open-frame UUV, included inside <body name="vehicle">.
  ASSUMPTIONS (the paper gives only the dry mass): a 1.0 x 0.7 x 0.5 m frame of uniform density,
  140 kg, CG at the body origin, inertia of that box (rounded); four horizontal thrusters in an X
  at (+-0.5, +-0.35, 0) m angled +-45 deg so that every thruster line passes 0.60 m from the CG.
  Thrust acts along each site's x axis.
-->
<mujoco>
  <inertial pos="0 0 0" mass="140" diaginertia="8.6 14.6 17.4"/>
  <geom name="hull" type="box" size="0.5 0.35 0.25" rgba="0.9 0.6 0.1 0.6"
        contype="0" conaffinity="0" mass="0"/>
  <site name="thruster_1" pos=" 0.5  0.35 0" euler="0 0 -0.7853981633974483" size="0.04"/>
  <site name="thruster_2" pos=" 0.5 -0.35 0" euler="0 0  0.7853981633974483" size="0.04"/>
  <site name="thruster_3" pos="-0.5  0.35 0" euler="0 0  0.7853981633974483" size="0.04"/>
  <site name="thruster_4" pos="-0.5 -0.35 0" euler="0 0 -0.7853981633974483" size="0.04"/>
</mujoco>
