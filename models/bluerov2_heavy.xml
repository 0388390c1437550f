<!--
  BlueROV2 Heavy (Blue Robotics): 13.5 kg, eight T200 thrusters, fully actuated in 6 DOF.
  Parameters of von Benzon et al., J. Mar. Sci. Eng. 10(12):1898, 2022 (the rigid body here,
  the hydrodynamics in bluerov2_heavy_hydrodynamics.xml, whose header gives the citation and
  the provenance of the numbers).  World frame NED (x north, y east, z down), gravity +z.
  The joint set written here is the free (6-DOF) one; load_vehicle(..., joints="planar")
  replaces it by slide x, slide y, hinge z, where only the horizontal thrusters T1-T4 act (the
  vertical ones have zero columns in the 3x8 planar allocation and get zero force).
  MuJoCo integrates the rigid body only: added mass, damping, buoyancy and disturbances are
  applied by marine_pbc through mjcb_control, so the model has no MuJoCo-side damping,
  armature, fluid forces or contacts.

  Rigid body: m = 13.5 kg, I = diag(0.26, 0.23, 0.37) kg m^2 about the CG, CG at the body origin.
  Thrusters (Heavy layout; body frame x forward, y starboard, z down; thrust along each site's
  x axis, one unit of ctrl = 1 N):
    horizontal T1..T4 at (+-0.156, +-0.111, 0.085) m, at +-45 deg in the horizontal plane:
      T1 ( 0.156,  0.111) dir ( 1, -1, 0)/sqrt2     T2 ( 0.156, -0.111) dir ( 1, 1, 0)/sqrt2
      T3 (-0.156,  0.111) dir (-1, -1, 0)/sqrt2     T4 (-0.156, -0.111) dir (-1, 1, 0)/sqrt2
    vertical T5..T8 at (+-0.12, +-0.218, 0) m, thrust along -z (up):
      T5 (0.12, 0.218), T6 (0.12, -0.218), T7 (-0.12, 0.218), T8 (-0.12, -0.218).
  Thruster force limits: +-30.4 N, the T200 thrust at full command of the article's fit
  F(V) = -140.3 V^9 + 389.9 V^7 - 404.1 V^5 + 176.0 V^3 + 8.9 V (V = +-1).  The maker's data say
  forward thrust is about 30 % larger than reverse; this symmetric limit does not model that.
  ASSUMPTION (drawing only, no mass): the hull box is the Heavy's 0.457 x 0.575 x 0.254 m
  outline.
-->
<mujoco model="bluerov2_heavy">
  <compiler angle="radian"/>
  <option timestep="0.01" integrator="RK4" gravity="0 0 9.81" density="0" viscosity="0"/>
  <include file="bluerov2_heavy_hydrodynamics.xml"/>
  <worldbody>
    <body name="vehicle">
      <freejoint name="vehicle_root"/>
      <inertial pos="0 0 0" mass="13.5" diaginertia="0.26 0.23 0.37"/>
      <geom name="hull" type="box" size="0.2285 0.2875 0.127" rgba="0.2 0.4 0.9 0.6"
            contype="0" conaffinity="0" mass="0"/>
      <site name="thruster_1" pos=" 0.156  0.111 0.085" euler="0 0 -0.7853981633974483" size="0.02"/>
      <site name="thruster_2" pos=" 0.156 -0.111 0.085" euler="0 0  0.7853981633974483" size="0.02"/>
      <site name="thruster_3" pos="-0.156  0.111 0.085" euler="0 0 -2.356194490192345" size="0.02"/>
      <site name="thruster_4" pos="-0.156 -0.111 0.085" euler="0 0  2.356194490192345" size="0.02"/>
      <site name="thruster_5" pos=" 0.12  0.218 0" euler="0 1.5707963267948966 0" size="0.02"/>
      <site name="thruster_6" pos=" 0.12 -0.218 0" euler="0 1.5707963267948966 0" size="0.02"/>
      <site name="thruster_7" pos="-0.12  0.218 0" euler="0 1.5707963267948966 0" size="0.02"/>
      <site name="thruster_8" pos="-0.12 -0.218 0" euler="0 1.5707963267948966 0" size="0.02"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="thruster_1" site="thruster_1" gear="1 0 0 0 0 0" ctrllimited="true" ctrlrange="-30.4 30.4"/>
    <motor name="thruster_2" site="thruster_2" gear="1 0 0 0 0 0" ctrllimited="true" ctrlrange="-30.4 30.4"/>
    <motor name="thruster_3" site="thruster_3" gear="1 0 0 0 0 0" ctrllimited="true" ctrlrange="-30.4 30.4"/>
    <motor name="thruster_4" site="thruster_4" gear="1 0 0 0 0 0" ctrllimited="true" ctrlrange="-30.4 30.4"/>
    <motor name="thruster_5" site="thruster_5" gear="1 0 0 0 0 0" ctrllimited="true" ctrlrange="-30.4 30.4"/>
    <motor name="thruster_6" site="thruster_6" gear="1 0 0 0 0 0" ctrllimited="true" ctrlrange="-30.4 30.4"/>
    <motor name="thruster_7" site="thruster_7" gear="1 0 0 0 0 0" ctrllimited="true" ctrlrange="-30.4 30.4"/>
    <motor name="thruster_8" site="thruster_8" gear="1 0 0 0 0 0" ctrllimited="true" ctrlrange="-30.4 30.4"/>
  </actuator>
</mujoco>
