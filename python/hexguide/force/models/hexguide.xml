<!-- A HexGuide-like hexapod guide robot: 7 kg body, six coxa-femur-tibia legs driven by
     torque-controlled motors (18 actuators), spherical feet, and the guide cane on a yaw
     hinge at the rear (a stiff spring-damper about its neutral angle; the user holds its
     handle). Lengths in m, masses in kg. Joint names: <leg>_coxa, <leg>_femur, <leg>_tibia;
     positive femur/tibia angles turn the link downwards.
     Every body's inertia is written out as an <inertial> (pos, mass, fullinertia in the body
     frame): the values MuJoCo derives from the geoms (capsule links of 0.10, 0.25 and 0.13 kg,
     the 0.02 kg foot sphere merged into the tibia, the 7 kg box, the 0.3 kg cane), so that the
     simulator (MuJoCo) and the on-robot dynamics (Pinocchio, whose MJCF reader does not derive
     inertia from capsules) read the same numbers. Both ignore the geoms' own masses, kept to show what the inertials
     were made from (tests/python/test_force_dynamics.py derives them again). -->
<mujoco model="hexguide">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81"/>
  <default>
    <joint armature="0.01" damping="0.0"/>
    <geom contype="0" conaffinity="0" rgba="0.75 0.75 0.8 1"/>
    <motor ctrlrange="-12 12"/>
    <default class="foot">
      <geom type="sphere" size="0.02" contype="2" conaffinity="1" condim="3" friction="1.0 0.005 0.0001" rgba="0.2 0.2 0.2 1"/>
    </default>
  </default>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="20 20 0.1" contype="1" conaffinity="1" rgba="0.6 0.65 0.6 1"/>
    <body name="base" pos="0 0 0.16">
      <inertial pos="0 0 0" mass="7" fullinertia="0.0373333333333 0.116666666667 0.146533333333 0 0 0"/>
      <freejoint name="base"/>
      <geom name="torso" type="box" size="0.22 0.12 0.04" mass="7.0" contype="2" conaffinity="1" rgba="0.9 0.6 0.2 1"/>
      <site name="imu" pos="0 0 0" size="0.01"/>
      <body name="LF_coxa" pos="0.18 0.1 0" euler="0 0 45">
        <inertial pos="0.025 0 0" mass="0.1" fullinertia="1.51491891892e-05 5.4969009009e-05 5.4969009009e-05 0 0 0"/>
        <joint name="LF_coxa" type="hinge" axis="0 0 1" range="-60 60"/>
        <geom type="capsule" fromto="0 0 0 0.05 0 0" size="0.018" mass="0.10"/>
        <body name="LF_femur" pos="0.05 0 0">
          <inertial pos="0.05 0 0" mass="0.25" fullinertia="2.71875e-05 0.000316684027778 0.000316684027778 0 0 0"/>
          <joint name="LF_femur" type="hinge" axis="0 1 0" range="-90 90"/>
          <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.015" mass="0.25"/>
          <body name="LF_tibia" pos="0.1 0 0">
            <inertial pos="0.0763333333333 0 0" mass="0.15" fullinertia="1.23548493151e-05 0.000364966493151 0.000364966493151 0 0 0"/>
            <joint name="LF_tibia" type="hinge" axis="0 1 0" range="-30 160"/>
            <geom type="capsule" fromto="0 0 0 0.13 0 0" size="0.012" mass="0.13"/>
            <geom name="LF_foot" class="foot" pos="0.15 0 0" mass="0.02"/>
            <site name="LF_foot" pos="0.15 0 0" size="0.005"/>
          </body>
        </body>
      </body>
      <body name="LM_coxa" pos="0.0 0.13 0" euler="0 0 90">
        <inertial pos="0.025 0 0" mass="0.1" fullinertia="1.51491891892e-05 5.4969009009e-05 5.4969009009e-05 0 0 0"/>
        <joint name="LM_coxa" type="hinge" axis="0 0 1" range="-60 60"/>
        <geom type="capsule" fromto="0 0 0 0.05 0 0" size="0.018" mass="0.10"/>
        <body name="LM_femur" pos="0.05 0 0">
          <inertial pos="0.05 0 0" mass="0.25" fullinertia="2.71875e-05 0.000316684027778 0.000316684027778 0 0 0"/>
          <joint name="LM_femur" type="hinge" axis="0 1 0" range="-90 90"/>
          <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.015" mass="0.25"/>
          <body name="LM_tibia" pos="0.1 0 0">
            <inertial pos="0.0763333333333 0 0" mass="0.15" fullinertia="1.23548493151e-05 0.000364966493151 0.000364966493151 0 0 0"/>
            <joint name="LM_tibia" type="hinge" axis="0 1 0" range="-30 160"/>
            <geom type="capsule" fromto="0 0 0 0.13 0 0" size="0.012" mass="0.13"/>
            <geom name="LM_foot" class="foot" pos="0.15 0 0" mass="0.02"/>
            <site name="LM_foot" pos="0.15 0 0" size="0.005"/>
          </body>
        </body>
      </body>
      <body name="LR_coxa" pos="-0.18 0.1 0" euler="0 0 135">
        <inertial pos="0.025 0 0" mass="0.1" fullinertia="1.51491891892e-05 5.4969009009e-05 5.4969009009e-05 0 0 0"/>
        <joint name="LR_coxa" type="hinge" axis="0 0 1" range="-60 60"/>
        <geom type="capsule" fromto="0 0 0 0.05 0 0" size="0.018" mass="0.10"/>
        <body name="LR_femur" pos="0.05 0 0">
          <inertial pos="0.05 0 0" mass="0.25" fullinertia="2.71875e-05 0.000316684027778 0.000316684027778 0 0 0"/>
          <joint name="LR_femur" type="hinge" axis="0 1 0" range="-90 90"/>
          <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.015" mass="0.25"/>
          <body name="LR_tibia" pos="0.1 0 0">
            <inertial pos="0.0763333333333 0 0" mass="0.15" fullinertia="1.23548493151e-05 0.000364966493151 0.000364966493151 0 0 0"/>
            <joint name="LR_tibia" type="hinge" axis="0 1 0" range="-30 160"/>
            <geom type="capsule" fromto="0 0 0 0.13 0 0" size="0.012" mass="0.13"/>
            <geom name="LR_foot" class="foot" pos="0.15 0 0" mass="0.02"/>
            <site name="LR_foot" pos="0.15 0 0" size="0.005"/>
          </body>
        </body>
      </body>
      <body name="RF_coxa" pos="0.18 -0.1 0" euler="0 0 -45">
        <inertial pos="0.025 0 0" mass="0.1" fullinertia="1.51491891892e-05 5.4969009009e-05 5.4969009009e-05 0 0 0"/>
        <joint name="RF_coxa" type="hinge" axis="0 0 1" range="-60 60"/>
        <geom type="capsule" fromto="0 0 0 0.05 0 0" size="0.018" mass="0.10"/>
        <body name="RF_femur" pos="0.05 0 0">
          <inertial pos="0.05 0 0" mass="0.25" fullinertia="2.71875e-05 0.000316684027778 0.000316684027778 0 0 0"/>
          <joint name="RF_femur" type="hinge" axis="0 1 0" range="-90 90"/>
          <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.015" mass="0.25"/>
          <body name="RF_tibia" pos="0.1 0 0">
            <inertial pos="0.0763333333333 0 0" mass="0.15" fullinertia="1.23548493151e-05 0.000364966493151 0.000364966493151 0 0 0"/>
            <joint name="RF_tibia" type="hinge" axis="0 1 0" range="-30 160"/>
            <geom type="capsule" fromto="0 0 0 0.13 0 0" size="0.012" mass="0.13"/>
            <geom name="RF_foot" class="foot" pos="0.15 0 0" mass="0.02"/>
            <site name="RF_foot" pos="0.15 0 0" size="0.005"/>
          </body>
        </body>
      </body>
      <body name="RM_coxa" pos="0.0 -0.13 0" euler="0 0 -90">
        <inertial pos="0.025 0 0" mass="0.1" fullinertia="1.51491891892e-05 5.4969009009e-05 5.4969009009e-05 0 0 0"/>
        <joint name="RM_coxa" type="hinge" axis="0 0 1" range="-60 60"/>
        <geom type="capsule" fromto="0 0 0 0.05 0 0" size="0.018" mass="0.10"/>
        <body name="RM_femur" pos="0.05 0 0">
          <inertial pos="0.05 0 0" mass="0.25" fullinertia="2.71875e-05 0.000316684027778 0.000316684027778 0 0 0"/>
          <joint name="RM_femur" type="hinge" axis="0 1 0" range="-90 90"/>
          <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.015" mass="0.25"/>
          <body name="RM_tibia" pos="0.1 0 0">
            <inertial pos="0.0763333333333 0 0" mass="0.15" fullinertia="1.23548493151e-05 0.000364966493151 0.000364966493151 0 0 0"/>
            <joint name="RM_tibia" type="hinge" axis="0 1 0" range="-30 160"/>
            <geom type="capsule" fromto="0 0 0 0.13 0 0" size="0.012" mass="0.13"/>
            <geom name="RM_foot" class="foot" pos="0.15 0 0" mass="0.02"/>
            <site name="RM_foot" pos="0.15 0 0" size="0.005"/>
          </body>
        </body>
      </body>
      <body name="RR_coxa" pos="-0.18 -0.1 0" euler="0 0 -135">
        <inertial pos="0.025 0 0" mass="0.1" fullinertia="1.51491891892e-05 5.4969009009e-05 5.4969009009e-05 0 0 0"/>
        <joint name="RR_coxa" type="hinge" axis="0 0 1" range="-60 60"/>
        <geom type="capsule" fromto="0 0 0 0.05 0 0" size="0.018" mass="0.10"/>
        <body name="RR_femur" pos="0.05 0 0">
          <inertial pos="0.05 0 0" mass="0.25" fullinertia="2.71875e-05 0.000316684027778 0.000316684027778 0 0 0"/>
          <joint name="RR_femur" type="hinge" axis="0 1 0" range="-90 90"/>
          <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.015" mass="0.25"/>
          <body name="RR_tibia" pos="0.1 0 0">
            <inertial pos="0.0763333333333 0 0" mass="0.15" fullinertia="1.23548493151e-05 0.000364966493151 0.000364966493151 0 0 0"/>
            <joint name="RR_tibia" type="hinge" axis="0 1 0" range="-30 160"/>
            <geom type="capsule" fromto="0 0 0 0.13 0 0" size="0.012" mass="0.13"/>
            <geom name="RR_foot" class="foot" pos="0.15 0 0" mass="0.02"/>
            <site name="RR_foot" pos="0.15 0 0" size="0.005"/>
          </body>
        </body>
      </body>
      <body name="cane" pos="-0.22 0 0.04">
        <inertial pos="-0.225 0 0.175" mass="0.3" fullinertia="0.00322017270844 0.00851863276628 0.00531339149672 0 0.00412102448943 0"/>
        <joint name="cane_yaw" type="hinge" axis="0 0 1" range="-60 60" stiffness="150" damping="1.5" armature="0.002"/>
        <geom type="capsule" fromto="0 0 0 -0.45 0 0.35" size="0.01" mass="0.3" rgba="0.9 0.9 0.9 1"/>
        <site name="handle" pos="-0.45 0 0.35" size="0.015"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="LF_coxa" joint="LF_coxa"/>
    <motor name="LF_femur" joint="LF_femur"/>
    <motor name="LF_tibia" joint="LF_tibia"/>
    <motor name="LM_coxa" joint="LM_coxa"/>
    <motor name="LM_femur" joint="LM_femur"/>
    <motor name="LM_tibia" joint="LM_tibia"/>
    <motor name="LR_coxa" joint="LR_coxa"/>
    <motor name="LR_femur" joint="LR_femur"/>
    <motor name="LR_tibia" joint="LR_tibia"/>
    <motor name="RF_coxa" joint="RF_coxa"/>
    <motor name="RF_femur" joint="RF_femur"/>
    <motor name="RF_tibia" joint="RF_tibia"/>
    <motor name="RM_coxa" joint="RM_coxa"/>
    <motor name="RM_femur" joint="RM_femur"/>
    <motor name="RM_tibia" joint="RM_tibia"/>
    <motor name="RR_coxa" joint="RR_coxa"/>
    <motor name="RR_femur" joint="RR_femur"/>
    <motor name="RR_tibia" joint="RR_tibia"/>
  </actuator>
  <sensor>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_acc" site="imu"/>
  </sensor>
</mujoco>
