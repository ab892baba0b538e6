<?xml version="1.0"?>
<robot name="human">
  <!-- MoGaze-style human body, standing height 1.750 m. -->
  <link name="world"/>
  <link name="base_tx"/>
  <joint name="baseTransX" type="prismatic">
    <parent link="world"/><child link="base_tx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-20.000000" upper="20.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="base_ty"/>
  <joint name="baseTransY" type="prismatic">
    <parent link="base_tx"/><child link="base_ty"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-20.000000" upper="20.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="base_tz"/>
  <joint name="baseTransZ" type="prismatic">
    <parent link="base_ty"/><child link="base_tz"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-20.000000" upper="20.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="base_rx"/>
  <joint name="baseRotX" type="revolute">
    <parent link="base_tz"/><child link="base_rx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.141593" upper="3.141593" effort="1000" velocity="100"/>
  </joint>
  <link name="base_ry"/>
  <joint name="baseRotY" type="revolute">
    <parent link="base_rx"/><child link="base_ry"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.141593" upper="3.141593" effort="1000" velocity="100"/>
  </joint>
  <link name="base"/>
  <joint name="baseRotZ" type="revolute">
    <parent link="base_ry"/><child link="base"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1000.000000" upper="1000.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="pelvis_rx"/>
  <joint name="pelvisRotX" type="revolute">
    <parent link="base"/><child link="pelvis_rx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.698132" upper="0.698132" effort="1000" velocity="100"/>
  </joint>
  <link name="pelvis_ry"/>
  <joint name="pelvisRotY" type="revolute">
    <parent link="pelvis_rx"/><child link="pelvis_ry"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.698132" upper="1.570796" effort="1000" velocity="100"/>
  </joint>
  <link name="pelvis">
    <inertial><mass value="9.9400"/><origin xyz="0 0 0"/><inertia ixx="0.09940" iyy="0.09940" izz="0.09940" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="pelvisRotZ" type="revolute">
    <parent link="pelvis_ry"/><child link="pelvis"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.047198" upper="1.047198" effort="1000" velocity="100"/>
  </joint>
  <link name="torso_tx"/>
  <joint name="torsoTransX" type="prismatic">
    <parent link="pelvis"/><child link="torso_tx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="torso_ty"/>
  <joint name="torsoTransY" type="prismatic">
    <parent link="torso_tx"/><child link="torso_ty"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="torso_tz"/>
  <joint name="torsoTransZ" type="prismatic">
    <parent link="torso_ty"/><child link="torso_tz"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="torso_rx"/>
  <joint name="torsoRotX" type="revolute">
    <parent link="torso_tz"/><child link="torso_rx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.698132" upper="0.698132" effort="1000" velocity="100"/>
  </joint>
  <link name="torso_ry"/>
  <joint name="torsoRotY" type="revolute">
    <parent link="torso_rx"/><child link="torso_ry"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.523599" upper="1.570796" effort="1000" velocity="100"/>
  </joint>
  <link name="torso">
    <inertial><mass value="24.8500"/><origin xyz="0 0 0"/><inertia ixx="0.24850" iyy="0.24850" izz="0.24850" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="torsoRotZ" type="revolute">
    <parent link="torso_ry"/><child link="torso"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.872665" upper="0.872665" effort="1000" velocity="100"/>
  </joint>
  <link name="neck_tx"/>
  <joint name="neckTransX" type="prismatic">
    <parent link="torso"/><child link="neck_tx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="neck_ty"/>
  <joint name="neckTransY" type="prismatic">
    <parent link="neck_tx"/><child link="neck_ty"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="neck_tz"/>
  <joint name="neckTransZ" type="prismatic">
    <parent link="neck_ty"/><child link="neck_tz"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="neck_rx"/>
  <joint name="neckRotX" type="revolute">
    <parent link="neck_tz"/><child link="neck_rx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.698132" upper="0.698132" effort="1000" velocity="100"/>
  </joint>
  <link name="neck_ry"/>
  <joint name="neckRotY" type="revolute">
    <parent link="neck_rx"/><child link="neck_ry"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.872665" upper="1.047198" effort="1000" velocity="100"/>
  </joint>
  <link name="neck">
    <inertial><mass value="1.4000"/><origin xyz="0 0 0"/><inertia ixx="0.01400" iyy="0.01400" izz="0.01400" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="neckRotZ" type="revolute">
    <parent link="neck_ry"/><child link="neck"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.221730" upper="1.221730" effort="1000" velocity="100"/>
  </joint>
  <link name="head_tx"/>
  <joint name="headTransX" type="prismatic">
    <parent link="neck"/><child link="head_tx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="head_ty"/>
  <joint name="headTransY" type="prismatic">
    <parent link="head_tx"/><child link="head_ty"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="head_tz"/>
  <joint name="headTransZ" type="prismatic">
    <parent link="head_ty"/><child link="head_tz"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="head_rx"/>
  <joint name="headRotX" type="revolute">
    <parent link="head_tz"/><child link="head_rx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.523599" upper="0.523599" effort="1000" velocity="100"/>
  </joint>
  <link name="head_ry"/>
  <joint name="headRotY" type="revolute">
    <parent link="head_rx"/><child link="head_ry"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.698132" upper="0.698132" effort="1000" velocity="100"/>
  </joint>
  <link name="head">
    <inertial><mass value="4.2700"/><origin xyz="0 0 0"/><inertia ixx="0.04270" iyy="0.04270" izz="0.04270" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="headRotZ" type="revolute">
    <parent link="head_ry"/><child link="head"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.698132" upper="0.698132" effort="1000" velocity="100"/>
  </joint>
  <link name="linnerShoulder_tx"/>
  <joint name="linnerShoulderTransX" type="prismatic">
    <parent link="torso"/><child link="linnerShoulder_tx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="linnerShoulder_ty"/>
  <joint name="linnerShoulderTransY" type="prismatic">
    <parent link="linnerShoulder_tx"/><child link="linnerShoulder_ty"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="linnerShoulder_tz"/>
  <joint name="linnerShoulderTransZ" type="prismatic">
    <parent link="linnerShoulder_ty"/><child link="linnerShoulder_tz"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="linnerShoulder_rx"/>
  <joint name="linnerShoulderRotX" type="revolute">
    <parent link="linnerShoulder_tz"/><child link="linnerShoulder_rx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.349066" upper="0.523599" effort="1000" velocity="100"/>
  </joint>
  <link name="linnerShoulder_ry"/>
  <joint name="linnerShoulderRotY" type="revolute">
    <parent link="linnerShoulder_rx"/><child link="linnerShoulder_ry"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.349066" upper="0.349066" effort="1000" velocity="100"/>
  </joint>
  <link name="linnerShoulder">
    <inertial><mass value="1.9600"/><origin xyz="0 0 0"/><inertia ixx="0.01960" iyy="0.01960" izz="0.01960" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="linnerShoulderRotZ" type="revolute">
    <parent link="linnerShoulder_ry"/><child link="linnerShoulder"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.349066" upper="0.349066" effort="1000" velocity="100"/>
  </joint>
  <link name="lShoulder_tx"/>
  <joint name="lShoulderTransX" type="prismatic">
    <parent link="linnerShoulder"/><child link="lShoulder_tx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="lShoulder_ty"/>
  <joint name="lShoulderTransY" type="prismatic">
    <parent link="lShoulder_tx"/><child link="lShoulder_ty"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="lShoulder_tz"/>
  <joint name="lShoulderTransZ" type="prismatic">
    <parent link="lShoulder_ty"/><child link="lShoulder_tz"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="lShoulder_rx"/>
  <joint name="lShoulderRotX" type="revolute">
    <parent link="lShoulder_tz"/><child link="lShoulder_rx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.785398" upper="3.141593" effort="1000" velocity="100"/>
  </joint>
  <link name="lShoulder_ry"/>
  <joint name="lShoulderRotY" type="revolute">
    <parent link="lShoulder_rx"/><child link="lShoulder_ry"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.141593" upper="1.047198" effort="1000" velocity="100"/>
  </joint>
  <link name="lShoulder">
    <inertial><mass value="1.9600"/><origin xyz="0 0 0"/><inertia ixx="0.01960" iyy="0.01960" izz="0.01960" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="lShoulderRotZ" type="revolute">
    <parent link="lShoulder_ry"/><child link="lShoulder"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.570796" upper="1.570796" effort="1000" velocity="100"/>
  </joint>
  <link name="lElbow_tx"/>
  <joint name="lElbowTransX" type="prismatic">
    <parent link="lShoulder"/><child link="lElbow_tx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="lElbow_ty"/>
  <joint name="lElbowTransY" type="prismatic">
    <parent link="lElbow_tx"/><child link="lElbow_ty"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="lElbow_tz"/>
  <joint name="lElbowTransZ" type="prismatic">
    <parent link="lElbow_ty"/><child link="lElbow_tz"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="lElbow_rx"/>
  <joint name="lElbowRotX" type="revolute">
    <parent link="lElbow_tz"/><child link="lElbow_rx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.174533" upper="0.174533" effort="1000" velocity="100"/>
  </joint>
  <link name="lElbow_ry"/>
  <joint name="lElbowRotY" type="revolute">
    <parent link="lElbow_rx"/><child link="lElbow_ry"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.705260" upper="0.087266" effort="1000" velocity="100"/>
  </joint>
  <link name="lElbow">
    <inertial><mass value="1.1200"/><origin xyz="0 0 0"/><inertia ixx="0.01120" iyy="0.01120" izz="0.01120" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="lElbowRotZ" type="revolute">
    <parent link="lElbow_ry"/><child link="lElbow"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.570796" upper="1.570796" effort="1000" velocity="100"/>
  </joint>
  <link name="lWrist_tx"/>
  <joint name="lWristTransX" type="prismatic">
    <parent link="lElbow"/><child link="lWrist_tx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="lWrist_ty"/>
  <joint name="lWristTransY" type="prismatic">
    <parent link="lWrist_tx"/><child link="lWrist_ty"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="lWrist_tz"/>
  <joint name="lWristTransZ" type="prismatic">
    <parent link="lWrist_ty"/><child link="lWrist_tz"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="lWrist_rx"/>
  <joint name="lWristRotX" type="revolute">
    <parent link="lWrist_tz"/><child link="lWrist_rx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.523599" upper="0.523599" effort="1000" velocity="100"/>
  </joint>
  <link name="lWrist_ry"/>
  <joint name="lWristRotY" type="revolute">
    <parent link="lWrist_rx"/><child link="lWrist_ry"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.396263" upper="1.396263" effort="1000" velocity="100"/>
  </joint>
  <link name="lWrist">
    <inertial><mass value="0.4200"/><origin xyz="0 0 0"/><inertia ixx="0.00420" iyy="0.00420" izz="0.00420" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="lWristRotZ" type="revolute">
    <parent link="lWrist_ry"/><child link="lWrist"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.570796" upper="1.570796" effort="1000" velocity="100"/>
  </joint>
  <link name="rinnerShoulder_tx"/>
  <joint name="rinnerShoulderTransX" type="prismatic">
    <parent link="torso"/><child link="rinnerShoulder_tx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="rinnerShoulder_ty"/>
  <joint name="rinnerShoulderTransY" type="prismatic">
    <parent link="rinnerShoulder_tx"/><child link="rinnerShoulder_ty"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="rinnerShoulder_tz"/>
  <joint name="rinnerShoulderTransZ" type="prismatic">
    <parent link="rinnerShoulder_ty"/><child link="rinnerShoulder_tz"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="rinnerShoulder_rx"/>
  <joint name="rinnerShoulderRotX" type="revolute">
    <parent link="rinnerShoulder_tz"/><child link="rinnerShoulder_rx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.523599" upper="0.349066" effort="1000" velocity="100"/>
  </joint>
  <link name="rinnerShoulder_ry"/>
  <joint name="rinnerShoulderRotY" type="revolute">
    <parent link="rinnerShoulder_rx"/><child link="rinnerShoulder_ry"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.349066" upper="0.349066" effort="1000" velocity="100"/>
  </joint>
  <link name="rinnerShoulder">
    <inertial><mass value="1.9600"/><origin xyz="0 0 0"/><inertia ixx="0.01960" iyy="0.01960" izz="0.01960" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="rinnerShoulderRotZ" type="revolute">
    <parent link="rinnerShoulder_ry"/><child link="rinnerShoulder"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.349066" upper="0.349066" effort="1000" velocity="100"/>
  </joint>
  <link name="rShoulder_tx"/>
  <joint name="rShoulderTransX" type="prismatic">
    <parent link="rinnerShoulder"/><child link="rShoulder_tx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="rShoulder_ty"/>
  <joint name="rShoulderTransY" type="prismatic">
    <parent link="rShoulder_tx"/><child link="rShoulder_ty"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="rShoulder_tz"/>
  <joint name="rShoulderTransZ" type="prismatic">
    <parent link="rShoulder_ty"/><child link="rShoulder_tz"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="rShoulder_rx"/>
  <joint name="rShoulderRotX" type="revolute">
    <parent link="rShoulder_tz"/><child link="rShoulder_rx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.141593" upper="0.785398" effort="1000" velocity="100"/>
  </joint>
  <link name="rShoulder_ry"/>
  <joint name="rShoulderRotY" type="revolute">
    <parent link="rShoulder_rx"/><child link="rShoulder_ry"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.141593" upper="1.047198" effort="1000" velocity="100"/>
  </joint>
  <link name="rShoulder">
    <inertial><mass value="1.9600"/><origin xyz="0 0 0"/><inertia ixx="0.01960" iyy="0.01960" izz="0.01960" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="rShoulderRotZ" type="revolute">
    <parent link="rShoulder_ry"/><child link="rShoulder"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.570796" upper="1.570796" effort="1000" velocity="100"/>
  </joint>
  <link name="rElbow_tx"/>
  <joint name="rElbowTransX" type="prismatic">
    <parent link="rShoulder"/><child link="rElbow_tx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="rElbow_ty"/>
  <joint name="rElbowTransY" type="prismatic">
    <parent link="rElbow_tx"/><child link="rElbow_ty"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="rElbow_tz"/>
  <joint name="rElbowTransZ" type="prismatic">
    <parent link="rElbow_ty"/><child link="rElbow_tz"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="rElbow_rx"/>
  <joint name="rElbowRotX" type="revolute">
    <parent link="rElbow_tz"/><child link="rElbow_rx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.174533" upper="0.174533" effort="1000" velocity="100"/>
  </joint>
  <link name="rElbow_ry"/>
  <joint name="rElbowRotY" type="revolute">
    <parent link="rElbow_rx"/><child link="rElbow_ry"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.705260" upper="0.087266" effort="1000" velocity="100"/>
  </joint>
  <link name="rElbow">
    <inertial><mass value="1.1200"/><origin xyz="0 0 0"/><inertia ixx="0.01120" iyy="0.01120" izz="0.01120" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="rElbowRotZ" type="revolute">
    <parent link="rElbow_ry"/><child link="rElbow"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.570796" upper="1.570796" effort="1000" velocity="100"/>
  </joint>
  <link name="rWrist_tx"/>
  <joint name="rWristTransX" type="prismatic">
    <parent link="rElbow"/><child link="rWrist_tx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="rWrist_ty"/>
  <joint name="rWristTransY" type="prismatic">
    <parent link="rWrist_tx"/><child link="rWrist_ty"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="rWrist_tz"/>
  <joint name="rWristTransZ" type="prismatic">
    <parent link="rWrist_ty"/><child link="rWrist_tz"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="rWrist_rx"/>
  <joint name="rWristRotX" type="revolute">
    <parent link="rWrist_tz"/><child link="rWrist_rx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.523599" upper="0.523599" effort="1000" velocity="100"/>
  </joint>
  <link name="rWrist_ry"/>
  <joint name="rWristRotY" type="revolute">
    <parent link="rWrist_rx"/><child link="rWrist_ry"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.396263" upper="1.396263" effort="1000" velocity="100"/>
  </joint>
  <link name="rWrist">
    <inertial><mass value="0.4200"/><origin xyz="0 0 0"/><inertia ixx="0.00420" iyy="0.00420" izz="0.00420" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="rWristRotZ" type="revolute">
    <parent link="rWrist_ry"/><child link="rWrist"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.570796" upper="1.570796" effort="1000" velocity="100"/>
  </joint>
  <link name="lHip_tx"/>
  <joint name="lHipTransX" type="prismatic">
    <parent link="pelvis"/><child link="lHip_tx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="lHip_ty"/>
  <joint name="lHipTransY" type="prismatic">
    <parent link="lHip_tx"/><child link="lHip_ty"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="lHip_tz"/>
  <joint name="lHipTransZ" type="prismatic">
    <parent link="lHip_ty"/><child link="lHip_tz"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="lHip_rx"/>
  <joint name="lHipRotX" type="revolute">
    <parent link="lHip_tz"/><child link="lHip_rx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.523599" upper="0.872665" effort="1000" velocity="100"/>
  </joint>
  <link name="lHip_ry"/>
  <joint name="lHipRotY" type="revolute">
    <parent link="lHip_rx"/><child link="lHip_ry"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.181662" upper="0.523599" effort="1000" velocity="100"/>
  </joint>
  <link name="lHip">
    <inertial><mass value="7.0000"/><origin xyz="0 0 0"/><inertia ixx="0.07000" iyy="0.07000" izz="0.07000" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="lHipRotZ" type="revolute">
    <parent link="lHip_ry"/><child link="lHip"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.785398" upper="0.785398" effort="1000" velocity="100"/>
  </joint>
  <link name="lKnee_tx"/>
  <joint name="lKneeTransX" type="prismatic">
    <parent link="lHip"/><child link="lKnee_tx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="lKnee_ty"/>
  <joint name="lKneeTransY" type="prismatic">
    <parent link="lKnee_tx"/><child link="lKnee_ty"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="lKnee_tz"/>
  <joint name="lKneeTransZ" type="prismatic">
    <parent link="lKnee_ty"/><child link="lKnee_tz"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="lKnee_rx"/>
  <joint name="lKneeRotX" type="revolute">
    <parent link="lKnee_tz"/><child link="lKnee_rx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.087266" upper="0.087266" effort="1000" velocity="100"/>
  </joint>
  <link name="lKnee_ry"/>
  <joint name="lKneeRotY" type="revolute">
    <parent link="lKnee_rx"/><child link="lKnee_ry"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.087266" upper="2.792527" effort="1000" velocity="100"/>
  </joint>
  <link name="lKnee">
    <inertial><mass value="3.2550"/><origin xyz="0 0 0"/><inertia ixx="0.03255" iyy="0.03255" izz="0.03255" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="lKneeRotZ" type="revolute">
    <parent link="lKnee_ry"/><child link="lKnee"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.523599" upper="0.523599" effort="1000" velocity="100"/>
  </joint>
  <link name="lAnkle_tx"/>
  <joint name="lAnkleTransX" type="prismatic">
    <parent link="lKnee"/><child link="lAnkle_tx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="lAnkle_ty"/>
  <joint name="lAnkleTransY" type="prismatic">
    <parent link="lAnkle_tx"/><child link="lAnkle_ty"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="lAnkle_tz"/>
  <joint name="lAnkleTransZ" type="prismatic">
    <parent link="lAnkle_ty"/><child link="lAnkle_tz"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="lAnkle_rx"/>
  <joint name="lAnkleRotX" type="revolute">
    <parent link="lAnkle_tz"/><child link="lAnkle_rx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.523599" upper="0.523599" effort="1000" velocity="100"/>
  </joint>
  <link name="lAnkle_ry"/>
  <joint name="lAnkleRotY" type="revolute">
    <parent link="lAnkle_rx"/><child link="lAnkle_ry"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.523599" upper="0.872665" effort="1000" velocity="100"/>
  </joint>
  <link name="lAnkle">
    <inertial><mass value="1.0150"/><origin xyz="0 0 0"/><inertia ixx="0.01015" iyy="0.01015" izz="0.01015" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="lAnkleRotZ" type="revolute">
    <parent link="lAnkle_ry"/><child link="lAnkle"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.523599" upper="0.523599" effort="1000" velocity="100"/>
  </joint>
  <link name="lToe_tx"/>
  <joint name="lToeTransX" type="prismatic">
    <parent link="lAnkle"/><child link="lToe_tx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="lToe_ty"/>
  <joint name="lToeTransY" type="prismatic">
    <parent link="lToe_tx"/><child link="lToe_ty"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="lToe_tz"/>
  <joint name="lToeTransZ" type="prismatic">
    <parent link="lToe_ty"/><child link="lToe_tz"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="lToe_rx"/>
  <joint name="lToeRotX" type="revolute">
    <parent link="lToe_tz"/><child link="lToe_rx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.087266" upper="0.087266" effort="1000" velocity="100"/>
  </joint>
  <link name="lToe_ry"/>
  <joint name="lToeRotY" type="revolute">
    <parent link="lToe_rx"/><child link="lToe_ry"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.221730" upper="0.698132" effort="1000" velocity="100"/>
  </joint>
  <link name="lToe">
    <inertial><mass value="0.1400"/><origin xyz="0 0 0"/><inertia ixx="0.00140" iyy="0.00140" izz="0.00140" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="lToeRotZ" type="revolute">
    <parent link="lToe_ry"/><child link="lToe"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.087266" upper="0.087266" effort="1000" velocity="100"/>
  </joint>
  <link name="rHip_tx"/>
  <joint name="rHipTransX" type="prismatic">
    <parent link="pelvis"/><child link="rHip_tx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="rHip_ty"/>
  <joint name="rHipTransY" type="prismatic">
    <parent link="rHip_tx"/><child link="rHip_ty"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="rHip_tz"/>
  <joint name="rHipTransZ" type="prismatic">
    <parent link="rHip_ty"/><child link="rHip_tz"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="rHip_rx"/>
  <joint name="rHipRotX" type="revolute">
    <parent link="rHip_tz"/><child link="rHip_rx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.872665" upper="0.523599" effort="1000" velocity="100"/>
  </joint>
  <link name="rHip_ry"/>
  <joint name="rHipRotY" type="revolute">
    <parent link="rHip_rx"/><child link="rHip_ry"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.181662" upper="0.523599" effort="1000" velocity="100"/>
  </joint>
  <link name="rHip">
    <inertial><mass value="7.0000"/><origin xyz="0 0 0"/><inertia ixx="0.07000" iyy="0.07000" izz="0.07000" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="rHipRotZ" type="revolute">
    <parent link="rHip_ry"/><child link="rHip"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.785398" upper="0.785398" effort="1000" velocity="100"/>
  </joint>
  <link name="rKnee_tx"/>
  <joint name="rKneeTransX" type="prismatic">
    <parent link="rHip"/><child link="rKnee_tx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="rKnee_ty"/>
  <joint name="rKneeTransY" type="prismatic">
    <parent link="rKnee_tx"/><child link="rKnee_ty"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="rKnee_tz"/>
  <joint name="rKneeTransZ" type="prismatic">
    <parent link="rKnee_ty"/><child link="rKnee_tz"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="rKnee_rx"/>
  <joint name="rKneeRotX" type="revolute">
    <parent link="rKnee_tz"/><child link="rKnee_rx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.087266" upper="0.087266" effort="1000" velocity="100"/>
  </joint>
  <link name="rKnee_ry"/>
  <joint name="rKneeRotY" type="revolute">
    <parent link="rKnee_rx"/><child link="rKnee_ry"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.087266" upper="2.792527" effort="1000" velocity="100"/>
  </joint>
  <link name="rKnee">
    <inertial><mass value="3.2550"/><origin xyz="0 0 0"/><inertia ixx="0.03255" iyy="0.03255" izz="0.03255" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="rKneeRotZ" type="revolute">
    <parent link="rKnee_ry"/><child link="rKnee"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.523599" upper="0.523599" effort="1000" velocity="100"/>
  </joint>
  <link name="rAnkle_tx"/>
  <joint name="rAnkleTransX" type="prismatic">
    <parent link="rKnee"/><child link="rAnkle_tx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="rAnkle_ty"/>
  <joint name="rAnkleTransY" type="prismatic">
    <parent link="rAnkle_tx"/><child link="rAnkle_ty"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="rAnkle_tz"/>
  <joint name="rAnkleTransZ" type="prismatic">
    <parent link="rAnkle_ty"/><child link="rAnkle_tz"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="rAnkle_rx"/>
  <joint name="rAnkleRotX" type="revolute">
    <parent link="rAnkle_tz"/><child link="rAnkle_rx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.523599" upper="0.523599" effort="1000" velocity="100"/>
  </joint>
  <link name="rAnkle_ry"/>
  <joint name="rAnkleRotY" type="revolute">
    <parent link="rAnkle_rx"/><child link="rAnkle_ry"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.523599" upper="0.872665" effort="1000" velocity="100"/>
  </joint>
  <link name="rAnkle">
    <inertial><mass value="1.0150"/><origin xyz="0 0 0"/><inertia ixx="0.01015" iyy="0.01015" izz="0.01015" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="rAnkleRotZ" type="revolute">
    <parent link="rAnkle_ry"/><child link="rAnkle"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.523599" upper="0.523599" effort="1000" velocity="100"/>
  </joint>
  <link name="rToe_tx"/>
  <joint name="rToeTransX" type="prismatic">
    <parent link="rAnkle"/><child link="rToe_tx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="rToe_ty"/>
  <joint name="rToeTransY" type="prismatic">
    <parent link="rToe_tx"/><child link="rToe_ty"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="rToe_tz"/>
  <joint name="rToeTransZ" type="prismatic">
    <parent link="rToe_ty"/><child link="rToe_tz"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.000000" upper="3.000000" effort="1000" velocity="100"/>
  </joint>
  <link name="rToe_rx"/>
  <joint name="rToeRotX" type="revolute">
    <parent link="rToe_tz"/><child link="rToe_rx"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.087266" upper="0.087266" effort="1000" velocity="100"/>
  </joint>
  <link name="rToe_ry"/>
  <joint name="rToeRotY" type="revolute">
    <parent link="rToe_rx"/><child link="rToe_ry"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.221730" upper="0.698132" effort="1000" velocity="100"/>
  </joint>
  <link name="rToe">
    <inertial><mass value="0.1400"/><origin xyz="0 0 0"/><inertia ixx="0.00140" iyy="0.00140" izz="0.00140" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="rToeRotZ" type="revolute">
    <parent link="rToe_ry"/><child link="rToe"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.087266" upper="0.087266" effort="1000" velocity="100"/>
  </joint>
  <link name="headTop"/>
  <joint name="headTop_fixed" type="fixed">
    <parent link="head"/><child link="headTop"/>
    <origin xyz="0.000000 0.000000 0.227500" rpy="0 0 0"/>
  </joint>
  <link name="eyes"/>
  <joint name="eyes_fixed" type="fixed">
    <parent link="head"/><child link="eyes"/>
    <origin xyz="0.078750 0.000000 0.115500" rpy="0 0 0"/>
  </joint>
  <link name="lHand"/>
  <joint name="lHand_fixed" type="fixed">
    <parent link="lWrist"/><child link="lHand"/>
    <origin xyz="0.000000 0.000000 -0.087500" rpy="0 0 0"/>
  </joint>
  <link name="rHand"/>
  <joint name="rHand_fixed" type="fixed">
    <parent link="rWrist"/><child link="rHand"/>
    <origin xyz="0.000000 0.000000 -0.087500" rpy="0 0 0"/>
  </joint>
  <link name="lFingertip"/>
  <joint name="lFingertip_fixed" type="fixed">
    <parent link="lWrist"/><child link="lFingertip"/>
    <origin xyz="0.000000 0.000000 -0.189000" rpy="0 0 0"/>
  </joint>
  <link name="rFingertip"/>
  <joint name="rFingertip_fixed" type="fixed">
    <parent link="rWrist"/><child link="rFingertip"/>
    <origin xyz="0.000000 0.000000 -0.189000" rpy="0 0 0"/>
  </joint>
  <link name="lToeTip"/>
  <joint name="lToeTip_fixed" type="fixed">
    <parent link="lToe"/><child link="lToeTip"/>
    <origin xyz="0.070000 0.000000 0.000000" rpy="0 0 0"/>
  </joint>
  <link name="rToeTip"/>
  <joint name="rToeTip_fixed" type="fixed">
    <parent link="rToe"/><child link="rToeTip"/>
    <origin xyz="0.070000 0.000000 0.000000" rpy="0 0 0"/>
  </joint>
  <link name="lHeel"/>
  <joint name="lHeel_fixed" type="fixed">
    <parent link="lAnkle"/><child link="lHeel"/>
    <origin xyz="-0.056000 0.000000 -0.068250" rpy="0 0 0"/>
  </joint>
  <link name="rHeel"/>
  <joint name="rHeel_fixed" type="fixed">
    <parent link="rAnkle"/><child link="rHeel"/>
    <origin xyz="-0.056000 0.000000 -0.068250" rpy="0 0 0"/>
  </joint>
</robot>
