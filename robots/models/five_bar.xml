<!-- The thesis five-bar (Briot 2007, 5.3.1; robots/five_bar.py) as MJCF, written at the pose
     C = (0, 0.25) m (the joints' ref attributes hold those angles, so q1, q2 are the absolute
     link angles and qB, qD the relative ones, as in the built-in robot). Two root chains,
     closed at C by a <connect>; gravity along -z, normal to the plane. -->
<mujoco model="five_bar">
<compiler angle="radian"/>
<option gravity="0 0 -9.81"/>
<worldbody>
<body name="link1" pos="-0.2 0.0 0" euler="0 0 1.771946773592066">
  <joint name="q1" type="hinge" axis="0 0 1" ref="1.771946773592066"/>
  <inertial pos="0.125 0 0" mass="2.81" diaginertia="2e-08 0.02 0.02"/>
  <body name="link2" pos="0.25 0.0 0" euler="0 0 -1.7517827780414443">
  <joint name="qB" type="hinge" axis="0 0 1" ref="-1.7517827780414443"/>
  <inertial pos="0.125 0 0" mass="1.41" diaginertia="1e-08 0.01 0.01"/>
  <site name="C_left" pos="0.25 0 0"/></body></body>
<body name="link4" pos="0.2 0.0 0" euler="0 0 1.3696458799977271">
  <joint name="q2" type="hinge" axis="0 0 1" ref="1.3696458799977271"/>
  <inertial pos="0.125 0 0" mass="2.81" diaginertia="2e-08 0.02 0.02"/>
  <body name="link3" pos="0.25 0.0 0" euler="0 0 1.7517827780414443">
  <joint name="qD" type="hinge" axis="0 0 1" ref="1.7517827780414443"/>
  <inertial pos="0.125 0 0" mass="1.41" diaginertia="1e-08 0.01 0.01"/>
  <site name="C_right" pos="0.25 0 0"/></body></body>
</worldbody>
<equality><connect name="C" body1="link2" body2="link3" anchor="0.25 0 0"/></equality>
<actuator><motor name="m1" joint="q1"/><motor name="m2" joint="q2"/></actuator>
</mujoco>
