<!--
  Hydrodynamic coefficients of the open-frame UUV of Donaire, Romero & Perez (2017), section 5.
  This file is the ONE place these numbers live; both vehicle models include it and
  marine_pbc reads them from the compiled model (mjModel.numeric_*).

  Body frame: x forward, y starboard, z down; DOF order [u, v, w, p, q, r].
  The paper gives the horizontal-plane (surge, sway, yaw) data only:
    M = M_RB + M_A = [[290, 0, 0], [0, 404, 50], [0, 50, 132]]   (u, v, r)
    D = diag(95 + 268|v|, 613 + 164|u|, 105)   (printed so: surge damped by |v|, sway by |u|;
                                               reproduced exactly as printed)
  With the rigid body of open_frame_uuv_hull.xml (140 kg, Izz = 17.4 kg m^2, CG at the origin):
    X_udot = 290 - 140 = 150, Y_vdot = 404 - 140 = 264, Y_rdot = N_vdot = 50,
    N_rdot = 132 - 17.4 = 114.6.
  ASSUMPTIONS (not in the paper; plausible for a ~1 m open frame): heave, roll and pitch
  added mass, damping and the centre of buoyancy below.  They do not enter the planar case.
-->
<mujoco>
  <custom>
    <!-- Added mass M_A, 6x6 row-major, symmetric [kg, kg m, kg m^2]. -->
    <numeric name="marine_pbc_added_mass" data="
      150   0    0    0    0    0
        0 264    0    0    0   50
        0   0  350    0    0    0
        0   0    0   12    0    0
        0   0    0    0   25    0
        0  50    0    0    0  114.6"/>
    <!-- Linear damping D_L, 6x6 row-major [N s/m, N m s/rad]. -->
    <numeric name="marine_pbc_damping_linear" data="
      95   0   0   0   0   0
       0 613   0   0   0   0
       0   0 700   0   0   0
       0   0   0  60   0   0
       0   0   0   0  80   0
       0   0   0   0   0 105"/>
    <!-- Quadratic damping as (i, j, k, value) quadruples: D[i, j] += value * |nu_k|.
         (0, 0, 1, 268): surge damped by |v|; (1, 1, 0, 164): sway damped by |u| (paper, as printed). -->
    <numeric name="marine_pbc_damping_quadratic" data="
      0 0 1 268
      1 1 0 164
      2 2 2 500
      3 3 3 20
      4 4 4 30"/>
    <!-- Buoyancy B [N] (neutrally buoyant: B = W = 140 kg * 9.81 m/s^2). -->
    <numeric name="marine_pbc_buoyancy" data="1373.4"/>
    <!-- Centre of buoyancy in the body frame [m] (10 cm above the CG: z is down). -->
    <numeric name="marine_pbc_center_of_buoyancy" data="0 0 -0.1"/>
  </custom>
</mujoco>
