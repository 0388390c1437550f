<!--
  Hydrodynamic coefficients of the BlueROV2 Heavy (Blue Robotics), from
    M. von Benzon, F. F. Sorensen, E. Uth, J. Jouffroy, J. Liniger, S. Pedersen,
    "An Open-Source Benchmark Simulator: Control of a BlueROV2 Underwater Robot",
    J. Mar. Sci. Eng. 10(12):1898, 2022, https://doi.org/10.3390/jmse10121898
  (damping identified in a test tank; added mass empirical).  The values are as transcribed,
  identically, by two independent open-source projects; the article itself was not available
  to us, so they are not checked against its tables.
  This file is the ONE place these numbers live; bluerov2_heavy.xml includes it and
  marine_pbc reads them from the compiled model (mjModel.numeric_*).  The rigid body (13.5 kg,
  I = diag(0.26, 0.23, 0.37) kg m^2, CG at the origin) is in bluerov2_heavy.xml.

  Body frame: x forward, y starboard, z down; DOF order [u, v, w, p, q, r].
  The article's model is diagonal: no added-mass or damping couplings.
  Buoyancy: B = rho g V = 1000 kg/m^3 * 9.81 m/s^2 * 0.0134 m^3 = 131.454 N (fresh water, as in
  the article's model), against the weight W = 13.5 kg * 9.81 m/s^2 = 132.435 N: the vehicle is
  0.981 N (0.74 %) heavy and sinks slowly when unpowered.
-->
<mujoco>
  <custom>
    <!-- Added mass M_A = diag(X_udot, Y_vdot, Z_wdot, K_pdot, M_qdot, N_rdot) as positive
         magnitudes, 6x6 row-major [kg, kg m^2]. -->
    <numeric name="marine_pbc_added_mass" data="
      6.36 0    0     0     0     0
      0    7.12 0     0     0     0
      0    0    18.68 0     0     0
      0    0    0     0.189 0     0
      0    0    0     0     0.135 0
      0    0    0     0     0     0.222"/>
    <!-- Linear damping D_L = diag(13.7, 0, 33.0, 0, 0.8, 0), 6x6 row-major [N s/m, N m s/rad]. -->
    <numeric name="marine_pbc_damping_linear" data="
      13.7 0 0    0 0   0
      0    0 0    0 0   0
      0    0 33.0 0 0   0
      0    0 0    0 0   0
      0    0 0    0 0.8 0
      0    0 0    0 0   0"/>
    <!-- Quadratic damping as (i, j, k, value) quadruples, D[i, j] += value * |nu_k|: the
         article's diagonal |nu_i| nu_i terms 141, 217, 190, 1.19, 0.47, 1.5
         [N s^2/m^2, N m s^2/rad^2]. -->
    <numeric name="marine_pbc_damping_quadratic" data="
      0 0 0 141
      1 1 1 217
      2 2 2 190
      3 3 3 1.19
      4 4 4 0.47
      5 5 5 1.5"/>
    <!-- Buoyancy B = rho g V [N] (1000 * 9.81 * 0.0134; slightly less than W = 132.435 N). -->
    <numeric name="marine_pbc_buoyancy" data="131.454"/>
    <!-- Centre of buoyancy in the body frame [m]: 10 mm above the CG (z is down). -->
    <numeric name="marine_pbc_center_of_buoyancy" data="0 0 -0.01"/>
  </custom>
</mujoco>
