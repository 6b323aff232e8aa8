<!-- Planar 3-RRR in the vertical x-y plane (gravity along -y), for crossing's model-file
     loader (docs/robots.md). Base joints a1..a3 (actuated) on a circle of radius 0.5 m at
     90, 210, 330 deg; proximal links 0.35 m (1.0 kg), distal links 0.35 m (0.8 kg), each with its
     centre of mass at mid-length; platform joints on a circle of radius 0.12 m, platform
     1.5 kg, Izz 0.012 kg m^2 about its centre (site "centre"). Leg 1 carries the platform
     (joint c1); legs 2 and 3 close on it with <connect>. Written at the pose
     x = 0.0, y = 0.0, phi = 0.0 (the joints' ref), all elbows in mode +1; the
     elbow ranges b_i in [-2.94, -0.2] rad keep every leg in that working mode, away from
     its stretched and folded (Type 1) poses. -->
<mujoco model="three_rrr">
<compiler angle="radian"/>
<option gravity="0 -9.81 0"/>
<worldbody>
<body name="proximal1" pos="3.061616997868383e-17 0.5 0" euler="0 0 -0.5738354525200304">
  <joint name="a1" type="hinge" axis="0 0 1" ref="-0.5738354525200304"/>
  <inertial pos="0.175 0 0" mass="1.0" diaginertia="0.001 0.010208333333333331 0.010208333333333331"/>
  <body name="distal1" pos="0.35 0.0 0" euler="0 0 -1.993921748549732">
  <joint name="b1" type="hinge" axis="0 0 1" ref="-1.993921748549732" range="-2.94 -0.2"/>
  <inertial pos="0.175 0 0" mass="0.8" diaginertia="0.001 0.008166666666666666 0.008166666666666666"/>
  <site name="tip1" pos="0.35 0 0"/>
  <body name="platform" pos="0.35 0 0" euler="0 0 2.5677572010697625">
  <joint name="c1" type="hinge" axis="0 0 1" ref="2.5677572010697625"/>
  <!-- Ixx, Iyy of every link never enter the planar dynamics; they are chosen to satisfy
       the triangle inequality of principal moments (MuJoCo and crossing refuse a body that
       breaks it) with a margin for finite differences on Izz and Iyy -->
  <inertial pos="-7.347880794884118e-18 -0.12 0" mass="1.5" diaginertia="0.03 0.03 0.012"/>
  <site name="centre" pos="-7.347880794884118e-18 -0.12 0"/>
</body></body></body>
<body name="proximal2" pos="-0.4330127018922193 -0.25000000000000006 0" euler="0 0 1.5205596498731653">
  <joint name="a2" type="hinge" axis="0 0 1" ref="1.5205596498731653"/>
  <inertial pos="0.175 0 0" mass="1.0" diaginertia="0.001 0.010208333333333331 0.010208333333333331"/>
  <body name="distal2" pos="0.35 0.0 0" euler="0 0 -1.9939217485497323">
  <joint name="b2" type="hinge" axis="0 0 1" ref="-1.9939217485497323" range="-2.94 -0.2"/>
  <inertial pos="0.175 0 0" mass="0.8" diaginertia="0.001 0.008166666666666666 0.008166666666666666"/>
  <site name="tip2" pos="0.35 0 0"/>
  </body></body>
<body name="proximal3" pos="0.4330127018922192 -0.2500000000000002 0" euler="0 0 -2.6682305549132264">
  <joint name="a3" type="hinge" axis="0 0 1" ref="-2.6682305549132264"/>
  <inertial pos="0.175 0 0" mass="1.0" diaginertia="0.001 0.010208333333333331 0.010208333333333331"/>
  <body name="distal3" pos="0.35 0.0 0" euler="0 0 -1.9939217485497318">
  <joint name="b3" type="hinge" axis="0 0 1" ref="-1.9939217485497318" range="-2.94 -0.2"/>
  <inertial pos="0.175 0 0" mass="0.8" diaginertia="0.001 0.008166666666666666 0.008166666666666666"/>
  <site name="tip3" pos="0.35 0 0"/>
  </body></body>
</worldbody>
<equality>
  <connect name="C2" body1="distal2" body2="platform" anchor="0.35 0 0"/>
  <connect name="C3" body1="distal3" body2="platform" anchor="0.35 0 0"/>
</equality>
<actuator>
  <motor name="m1" joint="a1"/>
  <motor name="m2" joint="a2"/>
  <motor name="m3" joint="a3"/>
</actuator>
</mujoco>
