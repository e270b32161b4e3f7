<?xml version="1.0"?>
<!--
  The 7-DOF right arm of the human model used by Virga et al. (2018), written for advplan from
  the facts in shared/data/human-arm-facts.md (kinematics of baxter-flowers/human_moveit_config,
  urdf/human.urdf at HEAD). Collision geometry is advplan's own: the original has none.
  Frames: torso is the pelvis frame of the original (x forward, y to the left, z up); at zero
  angles the arm points sideways along -y (T-pose). See README.md beside this file.
-->
<robot name="human_arm">
  <material name="skin"><color rgba="0.85 0.7 0.6 1"/></material>

  <link name="torso">
    <!-- The trunk as a box, narrower than the shoulders so that a hanging arm clears it. -->
    <collision>
      <origin xyz="0 0 0.21" rpy="0 0 0"/>
      <geometry><box size="0.20 0.24 0.42"/></geometry>
    </collision>
  </link>

  <link name="shoulder_center"/>
  <joint name="shoulder_center_joint" type="fixed">
    <parent link="torso"/>
    <child link="shoulder_center"/>
    <!-- spine_0 (0.0726248956383) + shoulder_center (0.275888061853) with the spine at zero -->
    <origin xyz="0 0 0.3485129574913" rpy="0 0 0"/>
  </joint>

  <link name="arm_mount"/>
  <joint name="arm_mount_joint" type="fixed">
    <parent link="shoulder_center"/>
    <child link="arm_mount"/>
    <origin xyz="0 -0.181172520845 -0.00609526854636" rpy="0 0 -1.57079632679"/>
  </joint>

  <!-- Spherical shoulder as three revolute joints with coincident origins. -->
  <link name="shoulder_0_link"/>
  <joint name="shoulder_0" type="revolute">
    <parent link="arm_mount"/>
    <child link="shoulder_0_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.57079632679" upper="1.57079632679" effort="1" velocity="1"/>
  </joint>

  <link name="shoulder_1_link"/>
  <joint name="shoulder_1" type="revolute">
    <parent link="shoulder_0_link"/>
    <child link="shoulder_1_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.57079632679" upper="2.35619449019" effort="1" velocity="1"/>
  </joint>

  <!-- Key link "shoulder": its origin is the shoulder joint centre; the upper arm runs along +x. -->
  <link name="shoulder">
    <visual>
      <origin xyz="0.147075804738 0 0" rpy="0 1.57079632679 0"/>
      <geometry><cylinder radius="0.05" length="0.294151609476"/></geometry>
      <material name="skin"/>
    </visual>
    <collision>
      <origin xyz="0.147075804738 0 0" rpy="0 1.57079632679 0"/>
      <geometry><cylinder radius="0.05" length="0.294151609476"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.05"/></geometry>
    </collision>
  </link>
  <joint name="shoulder_2" type="revolute">
    <parent link="shoulder_1_link"/>
    <child link="shoulder"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.57079632679" upper="1.57079632679" effort="1" velocity="1"/>
  </joint>

  <!-- Key link "elbow": its origin is the elbow joint centre; the forearm runs along +x. -->
  <link name="elbow">
    <visual>
      <origin xyz="0.137074736994 0 0" rpy="0 1.57079632679 0"/>
      <geometry><cylinder radius="0.035" length="0.274149473988"/></geometry>
      <material name="skin"/>
    </visual>
    <collision>
      <origin xyz="0.137074736994 0 0" rpy="0 1.57079632679 0"/>
      <geometry><cylinder radius="0.035" length="0.274149473988"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
  </link>
  <joint name="elbow_0" type="revolute">
    <parent link="shoulder"/>
    <child link="elbow"/>
    <origin xyz="0.294151609476 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0" upper="3.14159265359" effort="1" velocity="1"/>
  </joint>

  <!-- Wrist: three revolute joints with coincident origins at the end of the forearm. -->
  <link name="wrist_0_link"/>
  <joint name="wrist_0" type="revolute">
    <parent link="elbow"/>
    <child link="wrist_0_link"/>
    <origin xyz="0.274149473988 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.78539816339" upper="0.78539816339" effort="1" velocity="1"/>
  </joint>

  <link name="wrist_1_link"/>
  <joint name="wrist_1" type="revolute">
    <parent link="wrist_0_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.57079632679" upper="1.57079632679" effort="1" velocity="1"/>
  </joint>

  <!-- The palm: a plate whose normal is the wrist frame's z axis, as in the original's visual. -->
  <link name="wrist">
    <visual>
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <geometry><box size="0.1 0.07 0.025"/></geometry>
      <material name="skin"/>
    </visual>
    <collision>
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <geometry><box size="0.1 0.07 0.025"/></geometry>
    </collision>
  </link>
  <joint name="wrist_2" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.57079632679" upper="1.57079632679" effort="1" velocity="1"/>
  </joint>

  <!-- Key link "hand": the hand tip, 0.1 m beyond the wrist. -->
  <link name="hand"/>
  <joint name="hand_joint" type="fixed">
    <parent link="wrist"/>
    <child link="hand"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
  </joint>
</robot>
