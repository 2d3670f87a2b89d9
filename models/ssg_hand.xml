<mujoco model="ssg_hand">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" solver="Newton" iterations="20" ls_iterations="10"/>
  <asset>
    <mesh name="scoop_wedge" vertex="0.12 -0.055 0 0.12 0.055 0 0.12 -0.055 -0.0015 0.12 0.055 -0.0015 0.16 -0.055 -0.0015 0.16 0.055 -0.0015"/>
  </asset>
  <worldbody>
    <body name="palm" pos="0 0 0" gravcomp="1">
      <joint name="wrist_x" type="slide" axis="1 0 0" armature="0.05"/>
      <joint name="wrist_y" type="slide" axis="0 1 0" armature="0.05"/>
      <joint name="wrist_z" type="slide" axis="0 0 1" armature="0.05"/>
      <joint name="wrist_yaw" type="hinge" axis="0 0 1" armature="0.01"/>
      <joint name="wrist_pitch" type="hinge" axis="0 1 0" armature="0.01"/>
      <joint name="wrist_roll" type="hinge" axis="1 0 0" armature="0.01"/>
      <geom name="palm" type="box" pos="-0.01 0 0.05" size="0.01 0.06 0.05" mass="0.3" contype="68" conaffinity="3" friction="0.8 0.005 0.0001" rgba="0.3 0.3 0.35 1"/>
      <site name="wrist_ft" pos="-0.02 0 0.05" size="0.005"/>
      <site name="hand_u" pos="0 0 0" size="0.002"/>
      <body name="scoop" pos="0 0 0" gravcomp="1">
        <joint name="scoop_hinge" type="hinge" axis="0 -1 0" range="-0.6 2.2" limited="true" armature="0.002"/>
        <geom name="scoop_plate" type="box" pos="0.06 0 -0.00075" size="0.06 0.055 0.00075" mass="0.06" contype="12" conaffinity="3" priority="1" friction="0.3 0.005 0.0001" solref="0.02 1" rgba="0.85 0.55 0.2 1"/>
        <geom name="scoop_wedge" type="mesh" mesh="scoop_wedge" mass="0.02" contype="12" conaffinity="3" priority="1" friction="0.3 0.005 0.0001" solref="0.02 1" rgba="0.85 0.55 0.2 1"/>
        <site name="hand_h" pos="0 0 0" size="0.002"/>
      </body>
      <body name="finger_r" pos="0 -0.05 0.085">
        <inertial pos="0 0 0" mass="0.005" diaginertia="1e-7 1e-7 1e-7"/>
        <joint name="dove_r" type="hinge" axis="-1 0 0" range="-3.141592654 0" limited="true" armature="0.002"/>
        <site name="r_j0" pos="0 0 0" size="0.002"/>
        <body name="r1" pos="0 0 0">
          <joint name="flex_r1" type="hinge" axis="0 1 0" range="-0.3490658504 1.047197551" limited="true" stiffness="0.3" damping="0.01" armature="0.0005"/>
          <geom name="r1" type="capsule" fromto="0 0 0 0.045 0 0" size="0.008" mass="0.008" contype="20" conaffinity="107" friction="0.8 0.005 0.0001" rgba="0.2 0.5 0.8 1"/>
          <body name="r2" pos="0.045 0 0">
            <joint name="flex_r2" type="hinge" axis="0 1 0" range="-0.3490658504 1.047197551" limited="true" stiffness="0.3" damping="0.01" armature="0.0005"/>
            <geom name="r2" type="capsule" fromto="0 0 0 0.045 0 0" size="0.008" mass="0.008" contype="20" conaffinity="107" friction="0.8 0.005 0.0001" rgba="0.2 0.5 0.8 1"/>
            <site name="r_j1" pos="0 0 0" size="0.002"/>
            <body name="r3" pos="0.045 0 0">
              <joint name="flex_r3" type="hinge" axis="0 1 0" range="-0.3490658504 1.047197551" limited="true" stiffness="0.3" damping="0.01" armature="0.0005"/>
              <geom name="r3" type="capsule" fromto="0 0 0 0.045 0 0" size="0.008" mass="0.008" contype="20" conaffinity="107" friction="0.8 0.005 0.0001" rgba="0.2 0.5 0.8 1"/>
              <site name="r_j2" pos="0 0 0" size="0.002"/>
              <body name="r4" pos="0.045 0 0">
                <joint name="flex_r4" type="hinge" axis="0 1 0" range="-0.3490658504 1.047197551" limited="true" stiffness="0.3" damping="0.01" armature="0.0005"/>
                <geom name="r4" type="capsule" fromto="0 0 0 0.045 0 0" size="0.008" mass="0.008" contype="20" conaffinity="107" friction="0.8 0.005 0.0001" rgba="0.2 0.5 0.8 1"/>
                <site name="r_j3" pos="0 0 0" size="0.002"/>
                <site name="r_j4" pos="0.045 0 0" size="0.002"/>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="finger_l" pos="0 0.05 0.085">
        <inertial pos="0 0 0" mass="0.005" diaginertia="1e-7 1e-7 1e-7"/>
        <joint name="dove_l" type="hinge" axis="-1 0 0" range="0 3.141592654" limited="true" armature="0.002"/>
        <site name="l_j0" pos="0 0 0" size="0.002"/>
        <body name="l1" pos="0 0 0">
          <joint name="flex_l1" type="hinge" axis="0 1 0" range="-0.3490658504 1.047197551" limited="true" stiffness="0.3" damping="0.01" armature="0.0005"/>
          <geom name="l1" type="capsule" fromto="0 0 0 0.045 0 0" size="0.008" mass="0.008" contype="36" conaffinity="91" friction="0.8 0.005 0.0001" rgba="0.2 0.5 0.8 1"/>
          <body name="l2" pos="0.045 0 0">
            <joint name="flex_l2" type="hinge" axis="0 1 0" range="-0.3490658504 1.047197551" limited="true" stiffness="0.3" damping="0.01" armature="0.0005"/>
            <geom name="l2" type="capsule" fromto="0 0 0 0.045 0 0" size="0.008" mass="0.008" contype="36" conaffinity="91" friction="0.8 0.005 0.0001" rgba="0.2 0.5 0.8 1"/>
            <site name="l_j1" pos="0 0 0" size="0.002"/>
            <body name="l3" pos="0.045 0 0">
              <joint name="flex_l3" type="hinge" axis="0 1 0" range="-0.3490658504 1.047197551" limited="true" stiffness="0.3" damping="0.01" armature="0.0005"/>
              <geom name="l3" type="capsule" fromto="0 0 0 0.045 0 0" size="0.008" mass="0.008" contype="36" conaffinity="91" friction="0.8 0.005 0.0001" rgba="0.2 0.5 0.8 1"/>
              <site name="l_j2" pos="0 0 0" size="0.002"/>
              <body name="l4" pos="0.045 0 0">
                <joint name="flex_l4" type="hinge" axis="0 1 0" range="-0.3490658504 1.047197551" limited="true" stiffness="0.3" damping="0.01" armature="0.0005"/>
                <geom name="l4" type="capsule" fromto="0 0 0 0.045 0 0" size="0.008" mass="0.008" contype="36" conaffinity="91" friction="0.8 0.005 0.0001" rgba="0.2 0.5 0.8 1"/>
                <site name="l_j3" pos="0 0 0" size="0.002"/>
                <site name="l_j4" pos="0.045 0 0" size="0.002"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <contact>
    <exclude body1="palm" body2="r1"/>
    <exclude body1="palm" body2="l1"/>
  </contact>
  <tendon>
    <fixed name="flex">
      <joint joint="flex_r1" coef="1"/>
      <joint joint="flex_r2" coef="1"/>
      <joint joint="flex_r3" coef="1"/>
      <joint joint="flex_r4" coef="1"/>
      <joint joint="flex_l1" coef="1"/>
      <joint joint="flex_l2" coef="1"/>
      <joint joint="flex_l3" coef="1"/>
      <joint joint="flex_l4" coef="1"/>
    </fixed>
  </tendon>
  <actuator>
    <position name="wrist_x" joint="wrist_x" kp="5000" kv="120"/>
    <position name="wrist_y" joint="wrist_y" kp="5000" kv="120"/>
    <position name="wrist_z" joint="wrist_z" kp="400" kv="40"/>
    <position name="wrist_yaw" joint="wrist_yaw" kp="300" kv="6"/>
    <position name="wrist_pitch" joint="wrist_pitch" kp="300" kv="6"/>
    <position name="wrist_roll" joint="wrist_roll" kp="300" kv="6"/>
    <position name="dove_r" joint="dove_r" kp="5" kv="0.3"/>
    <position name="dove_l" joint="dove_l" kp="5" kv="0.3"/>
    <motor name="tendon" tendon="flex" gear="1" ctrlrange="0 0.5" ctrllimited="true"/>
    <position name="scoop" joint="scoop_hinge" kp="30" kv="1" forcerange="-1.5 1.5" forcelimited="true"/>
  </actuator>
  <sensor>
    <force name="wrist_force" site="wrist_ft"/>
    <torque name="wrist_torque" site="wrist_ft"/>
    <framepos name="hand_pos" objtype="site" objname="hand_h"/>
    <framequat name="hand_quat" objtype="site" objname="hand_h"/>
  </sensor>
</mujoco>
