<!--
  Fully actuated test variant of the paper's vehicle for 6-DOF tracking: the same rigid body and
  hydrodynamics (included files) plus four vertical thrusters (ASSUMPTION: at (+-0.3, +-0.25, 0) m,
  thrust along +z, i.e. down) that actuate heave, roll and pitch.  With the four horizontal X
  thrusters the 6x8 allocation matrix has full rank 6.  World frame NED, gravity +z.
-->
<mujoco model="open_frame_uuv_6dof">
  <compiler angle="radian"/>
  <option timestep="0.01" integrator="RK4" gravity="0 0 9.81" density="0" viscosity="0"/>
  <include file="open_frame_uuv_hydrodynamics.xml"/>
  <worldbody>
    <body name="vehicle">
      <freejoint name="vehicle_root"/>
      <include file="open_frame_uuv_hull.xml"/>
      <site name="thruster_5" pos=" 0.3  0.25 0" euler="0 -1.5707963267948966 0" size="0.04"/>
      <site name="thruster_6" pos=" 0.3 -0.25 0" euler="0 -1.5707963267948966 0" size="0.04"/>
      <site name="thruster_7" pos="-0.3  0.25 0" euler="0 -1.5707963267948966 0" size="0.04"/>
      <site name="thruster_8" pos="-0.3 -0.25 0" euler="0 -1.5707963267948966 0" size="0.04"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="thruster_1" site="thruster_1" gear="1 0 0 0 0 0" ctrllimited="true" ctrlrange="-150 150"/>
    <motor name="thruster_2" site="thruster_2" gear="1 0 0 0 0 0" ctrllimited="true" ctrlrange="-150 150"/>
    <motor name="thruster_3" site="thruster_3" gear="1 0 0 0 0 0" ctrllimited="true" ctrlrange="-150 150"/>
    <motor name="thruster_4" site="thruster_4" gear="1 0 0 0 0 0" ctrllimited="true" ctrlrange="-150 150"/>
    <motor name="thruster_5" site="thruster_5" gear="1 0 0 0 0 0" ctrllimited="true" ctrlrange="-150 150"/>
    <motor name="thruster_6" site="thruster_6" gear="1 0 0 0 0 0" ctrllimited="true" ctrlrange="-150 150"/>
    <motor name="thruster_7" site="thruster_7" gear="1 0 0 0 0 0" ctrllimited="true" ctrlrange="-150 150"/>
    <motor name="thruster_8" site="thruster_8" gear="1 0 0 0 0 0" ctrllimited="true" ctrlrange="-150 150"/>
  </actuator>
</mujoco>
