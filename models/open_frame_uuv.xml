<!--
  The open-frame UUV of Donaire, Romero & Perez (2017), section 5: 140 kg, four thrusters in an X.
  World frame is NED (x north, y east, z down), so gravity is +z.  The joint set written here is
  the free (6-DOF) one; marine_pbc replaces it by slide x, slide y, hinge z for the planar variant
  (load_vehicle(..., joints="planar")).  MuJoCo integrates the rigid body only: added mass,
  damping, buoyancy and disturbances are applied by marine_pbc through mjcb_control, exactly, so
  the model must have no MuJoCo-side damping, armature, fluid forces or contacts.
  Thruster force limits (ASSUMPTION): +-150 N, used when a scenario asks for the model's limits.
-->
<mujoco model="open_frame_uuv">
  <compiler angle="radian"/>
  <option timestep="0.01" integrator="RK4" gravity="0 0 9.81" density="0" viscosity="0"/>
  <include file="open_frame_uuv_hydrodynamics.xml"/>
  <worldbody>
    <body name="vehicle">
      <freejoint name="vehicle_root"/>
      <include file="open_frame_uuv_hull.xml"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="thruster_1" site="thruster_1" gear="1 0 0 0 0 0" ctrllimited="true" ctrlrange="-150 150"/>
    <motor name="thruster_2" site="thruster_2" gear="1 0 0 0 0 0" ctrllimited="true" ctrlrange="-150 150"/>
    <motor name="thruster_3" site="thruster_3" gear="1 0 0 0 0 0" ctrllimited="true" ctrlrange="-150 150"/>
    <motor name="thruster_4" site="thruster_4" gear="1 0 0 0 0 0" ctrllimited="true" ctrlrange="-150 150"/>
  </actuator>
</mujoco>
