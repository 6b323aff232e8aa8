<!-- A 3-RPS tilting platform for crossing's model-file loader (docs/robots.md, problems/
     three_rps_tilt.toml). Gravity along -z. Three legs at 90, 210, 330 deg: a passive hinge
     r_i on the base circle of radius 0.3 m, axis tangent to the circle; an actuated prismatic
     joint p_i along the leg (its value is the leg length [m], the slides' ref); a ball joint
     at the platform, on a circle of radius 0.15 m. Cylinders 1.0 kg (0.3 m, centre of mass at
     mid-length), rams 0.5 kg (centre of mass 0.15 m below the ball), platform 2.0 kg (a disc
     of radius 0.15 m; site "centre" at its centre). Leg 1 carries the platform (ball s1); legs 2
     and 3 close on it by site-form <connect>s (the ball joints s2, s3). No idle motion:
     9 joint velocities, 6 closure rows, 3 actuators; the platform's x, y and yaw follow its
     height, roll and pitch (the parasitic motion of a 3-RPS). Written assembled at the
     home pose: platform level at z = 0.4 m, every leg 0.427200 m long, every ball at its
     identity. Every body has its own <inertial>; geoms are visual only; the
     equality defaults make MuJoCo's closures nearly rigid (time constant 2 steps). -->
<mujoco model="three_rps">
<compiler angle="radian" autolimits="true"/>
<option gravity="0 0 -9.81" timestep="0.0002" integrator="RK4"/>
<default>
  <geom contype="0" conaffinity="0" density="0"/>
  <equality solref="0.0004 1" solimp="0.9999 0.9999 0.001"/>
</default>
<worldbody>
<body name="leg1" pos="1.83697019872103e-17 0.3 0" quat="3.01248891414597e-17 -5.46268417340984e-18 -0.178424805493737 0.98395355011531">
  <joint name="r1" type="hinge" axis="1 0 0"/>
  <inertial pos="0 0 0.15" mass="1.0" diaginertia="0.0075 0.0075 0.00045"/>
  <geom type="cylinder" fromto="0 0 0 0 0 0.3" size="0.03"/>
  <body name="ram1">
    <joint name="p1" type="slide" axis="0 0 1" ref="0.427200187265877" range="0.25 0.70"/>
    <inertial pos="0 0 0.277200187265877" mass="0.5" diaginertia="0.00375 0.00375 0.0001"/>
    <geom type="cylinder" fromto="0 0 0.127200187265877 0 0 0.427200187265877" size="0.02"/>
    <body name="platform" pos="0 0 0.427200187265877" quat="3.01248891414597e-17 5.46268417340984e-18 0.178424805493737 -0.98395355011531">
      <joint name="s1" type="ball"/>
      <inertial pos="-9.18485099360515e-18 -0.15 -0" mass="2.0" diaginertia="0.0113166666666667 0.0113166666666667 0.0225"/>
      <site name="centre" pos="-9.18485099360515e-18 -0.15 -0"/>
      <geom type="cylinder" pos="-9.18485099360515e-18 -0.15 -0" size="0.16999999999999998 0.01"/>
      <site name="plat2" pos="-0.129903810567666 -0.225 0"/>
      <site name="plat3" pos="0.129903810567666 -0.225 0"/>
    </body>
  </body>
</body>
<body name="leg2" pos="-0.259807621135332 -0.15 0" quat="0.852128770543743 -0.154520414222873 0.0892124027468683 -0.491976775057655">
  <joint name="r2" type="hinge" axis="1 0 0"/>
  <inertial pos="0 0 0.15" mass="1.0" diaginertia="0.0075 0.0075 0.00045"/>
  <geom type="cylinder" fromto="0 0 0 0 0 0.3" size="0.03"/>
  <body name="ram2">
    <joint name="p2" type="slide" axis="0 0 1" ref="0.427200187265877" range="0.25 0.70"/>
    <inertial pos="0 0 0.277200187265877" mass="0.5" diaginertia="0.00375 0.00375 0.0001"/>
    <geom type="cylinder" fromto="0 0 0.127200187265877 0 0 0.427200187265877" size="0.02"/>
    <site name="ram2_end" pos="0 0 0.427200187265877"/>
  </body>
</body>
<body name="leg3" pos="0.259807621135332 -0.15 0" quat="0.852128770543743 -0.154520414222873 -0.0892124027468683 0.491976775057655">
  <joint name="r3" type="hinge" axis="1 0 0"/>
  <inertial pos="0 0 0.15" mass="1.0" diaginertia="0.0075 0.0075 0.00045"/>
  <geom type="cylinder" fromto="0 0 0 0 0 0.3" size="0.03"/>
  <body name="ram3">
    <joint name="p3" type="slide" axis="0 0 1" ref="0.427200187265877" range="0.25 0.70"/>
    <inertial pos="0 0 0.277200187265877" mass="0.5" diaginertia="0.00375 0.00375 0.0001"/>
    <geom type="cylinder" fromto="0 0 0.127200187265877 0 0 0.427200187265877" size="0.02"/>
    <site name="ram3_end" pos="0 0 0.427200187265877"/>
  </body>
</body>
</worldbody>
<equality>
  <connect name="C2" site1="ram2_end" site2="plat2"/>
  <connect name="C3" site1="ram3_end" site2="plat3"/>
</equality>
<actuator>
  <motor name="m1" joint="p1"/>
  <motor name="m2" joint="p2"/>
  <motor name="m3" joint="p3"/>
</actuator>
</mujoco>
