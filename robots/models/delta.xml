<!-- A Clavel-type Delta robot for crossing's model-file loader (docs/robots.md, problems/
     delta_line.toml). Gravity along -z; the base in the plane z = 0, the platform below it.
     Three arms on actuated hinges a1, a2, a3 at 90, 210, 330 deg on a circle of radius
     R = 0.2 m, axes tangent to the circle (a positive angle lowers the arm; a_i is the
     angle of arm i below the horizontal); upper arms La = 0.35 m (0.5 kg, centre of
     mass at mid-length). Each forearm is a parallelogram of two rods of Lb = 0.4 m
     (0.05 kg each), 0.08 m apart along the hinge axis, with a ball joint at each end:
     each rod can spin about its own axis (six idle motions). Platform joints on a circle
     of radius r = 0.05 m; platform 0.4 kg (site "centre" at its centre). Rod 1a carries
     the platform (ball joint p1a); the five other rods close on it by site-form <connect>s.
     Written assembled at the pose (x, y, z) = (0.15, 0.01, -0.28) m (the start of
     problems/delta_line.toml), arms at a = (0.852106, 1.263411, 0.338569) rad (the
     hinges' ref), every ball at its identity: there the closures hold and MuJoCo's qpos0 is
     the seed. This pose lies outside the cone where the three parallelogram planes share a
     direction (det[t_i x u_i] = 0, t_i the hinge axis, u_i the forearm: the platform can
     tilt, the closure rows lose rank), on the side of it where the Type 2 surface
     det[u_1 u_2 u_3] = 0 lies near the all-flat pose (docs/robots.md). The hinge ranges
     keep the elbows outward. Every body has its
     own <inertial>; the geoms are visual only (no contact). The equality defaults make
     MuJoCo's closures nearly rigid (time constant 2 steps, impedance 0.9999).   -->
<mujoco model="delta">
<compiler angle="radian" autolimits="true"/>
<option gravity="0 0 -9.81" timestep="0.0002" integrator="RK4"/>
<default>
  <geom contype="0" conaffinity="0" density="0"/>
  <equality solref="0.0004 1" solimp="0.9999 0.9999 0.001"/>
</default>
<worldbody>
<body name="arm1" pos="1.22464679914735e-17 0.2 0" quat="0.643894235497979 -0.292233149201923 0.292233149201923 0.643894235497979">
  <joint name="a1" type="hinge" axis="0 1 0" ref="0.852106452923318" range="-0.6 1.6"/>
  <inertial pos="0.175 0 0" mass="0.5" diaginertia="2e-05 0.00510417 0.00510417"/>
  <geom type="capsule" fromto="0 0 0 0.35 0 0" size="0.012"/>
  <geom type="capsule" fromto="0.35 -0.04 0 0.35 0.04 0" size="0.008"/>
  <body name="rod1a" pos="0.35 -0.04 0" quat="0.180272704167497 0.926373263083869 0.0631612752298373 -0.324568918547084">
    <joint name="e1a" type="ball"/>
    <inertial pos="0 0 0.2" mass="0.05" diaginertia="0.000666667 0.000666667 9e-07"/>
    <geom type="capsule" fromto="0 0 0 0 0 0.4" size="0.005"/>
    <body name="platform" pos="0 0 0.4" quat="0.577323768344799 -0.408285765737872 -0.594987447900287 0.382086295018682">
      <joint name="p1a" type="ball" pos="0 0 0"/>
      <inertial pos="-0.04 -0.05 -0" mass="0.4" diaginertia="0.0005 0.0005 0.00098"/>
      <site name="centre" pos="-0.04 -0.05 -0"/>
      <geom type="cylinder" pos="-0.04 -0.05 -0" size="0.060000000000000005 0.005"/>
      <site name="plat1b" pos="-0.08 2.44929359829471e-18 0"/>
      <site name="plat2a" pos="-0.103301270189222 -0.0403589838486225 0"/>
      <site name="plat2b" pos="-0.0633012701892219 -0.109641016151378 0"/>
      <site name="plat3a" pos="-0.0166987298107781 -0.109641016151378 0"/>
      <site name="plat3b" pos="0.0233012701892219 -0.0403589838486225 0"/>
    </body>
  </body>
  <body name="rod1b" pos="0.35 0.04 0" quat="0.180272704167497 0.926373263083869 0.0631612752298373 -0.324568918547084">
    <joint name="e1b" type="ball"/>
    <inertial pos="0 0 0.2" mass="0.05" diaginertia="0.000666667 0.000666667 9e-07"/>
    <geom type="capsule" fromto="0 0 0 0 0 0.4" size="0.005"/>
    <site name="rod1b_end" pos="0 0 0.4"/>
  </body>
</body>
<body name="arm2" pos="-0.173205080756888 -0.1 0" quat="0.208872570403778 0.570400319180597 0.152838304886896 -0.779523045054405">
  <joint name="a2" type="hinge" axis="0 1 0" ref="1.26341068374514" range="-0.6 1.6"/>
  <inertial pos="0.175 0 0" mass="0.5" diaginertia="2e-05 0.00510417 0.00510417"/>
  <geom type="capsule" fromto="0 0 0 0.35 0 0" size="0.012"/>
  <geom type="capsule" fromto="0.35 -0.04 0 0.35 0.04 0" size="0.008"/>
  <body name="rod2a" pos="0.35 -0.04 0" quat="0.0890604960358044 -0.972136918695281 -0.0169043053182623 0.216176510789698">
    <joint name="e2a" type="ball"/>
    <inertial pos="0 0 0.2" mass="0.05" diaginertia="0.000666667 0.000666667 9e-07"/>
    <geom type="capsule" fromto="0 0 0 0 0 0.4" size="0.005"/>
    <site name="rod2a_end" pos="0 0 0.4"/>
  </body>
  <body name="rod2b" pos="0.35 0.04 0" quat="0.0890604960358044 -0.972136918695281 -0.0169043053182623 0.216176510789698">
    <joint name="e2b" type="ball"/>
    <inertial pos="0 0 0.2" mass="0.05" diaginertia="0.000666667 0.000666667 9e-07"/>
    <geom type="capsule" fromto="0 0 0 0 0 0.4" size="0.005"/>
    <site name="rod2b_end" pos="0 0 0.4"/>
  </body>
</body>
<body name="arm3" pos="0.173205080756888 -0.1 0" quat="0.952118493972297 0.043605037105031 0.162736213941902 -0.255119381558614">
  <joint name="a3" type="hinge" axis="0 1 0" ref="0.338568606501882" range="-0.6 1.6"/>
  <inertial pos="0.175 0 0" mass="0.5" diaginertia="2e-05 0.00510417 0.00510417"/>
  <geom type="capsule" fromto="0 0 0 0.35 0 0" size="0.012"/>
  <geom type="capsule" fromto="0.35 -0.04 0 0.35 0.04 0" size="0.008"/>
  <body name="rod3a" pos="0.35 -0.04 0" quat="0.399298082542705 -0.269160200201555 -0.876414787701757 0.00330874641856542">
    <joint name="e3a" type="ball"/>
    <inertial pos="0 0 0.2" mass="0.05" diaginertia="0.000666667 0.000666667 9e-07"/>
    <geom type="capsule" fromto="0 0 0 0 0 0.4" size="0.005"/>
    <site name="rod3a_end" pos="0 0 0.4"/>
  </body>
  <body name="rod3b" pos="0.35 0.04 0" quat="0.399298082542705 -0.269160200201555 -0.876414787701757 0.00330874641856542">
    <joint name="e3b" type="ball"/>
    <inertial pos="0 0 0.2" mass="0.05" diaginertia="0.000666667 0.000666667 9e-07"/>
    <geom type="capsule" fromto="0 0 0 0 0 0.4" size="0.005"/>
    <site name="rod3b_end" pos="0 0 0.4"/>
  </body>
</body>
</worldbody>
<equality>
  <connect name="C1b" site1="rod1b_end" site2="plat1b"/>
  <connect name="C2a" site1="rod2a_end" site2="plat2a"/>
  <connect name="C2b" site1="rod2b_end" site2="plat2b"/>
  <connect name="C3a" site1="rod3a_end" site2="plat3a"/>
  <connect name="C3b" site1="rod3b_end" site2="plat3b"/>
</equality>
<actuator>
  <motor name="m1" joint="a1"/>
  <motor name="m2" joint="a2"/>
  <motor name="m3" joint="a3"/>
</actuator>
</mujoco>
