<!-- Goal-selection scene (issue 23): the BRAVE arm, the table and four plastic cups like
     scene_cup.xml's (65 mm diameter, 100 mm tall, 100 g). "object" is the cup the user wants;
     "distractor_1..3" are the other candidates. A task with fewer candidates parks the unused
     distractors behind the stand, where the arm cannot reach. The goal's identity is known to
     the task's verdict and the user model only: the control design sees the candidates. -->
<mujoco model="brave_grasp_cup_choice">
  <include file="brave_arm.xml"/>
  <include file="table.xml"/>
  <default>
    <default class="graspable">
      <!-- collides with the table (1) and the arm (2); plastic/cardboard friction -->
      <geom contype="1" conaffinity="3" friction="0.5 0.005 0.0001" condim="4"/>
    </default>
  </default>
  <worldbody>
    <body name="object" pos="0.31 0 0.05">
      <freejoint name="object"/>
      <geom name="cup" class="graspable" type="cylinder" size="0.0325 0.05" mass="0.10" rgba="0.85 0.20 0.20 1"/>
      <site name="object_bottom" pos="0 0 -0.05" group="4"/>
      <site name="object_top" pos="0 0 0.05" group="4"/>
    </body>
    <body name="distractor_1" pos="-0.2 0.30 0.05">
      <freejoint name="distractor_1"/>
      <geom name="cup_2" class="graspable" type="cylinder" size="0.0325 0.05" mass="0.10" rgba="0.20 0.35 0.85 1"/>
    </body>
    <body name="distractor_2" pos="-0.2 -0.30 0.05">
      <freejoint name="distractor_2"/>
      <geom name="cup_3" class="graspable" type="cylinder" size="0.0325 0.05" mass="0.10" rgba="0.20 0.70 0.30 1"/>
    </body>
    <body name="distractor_3" pos="-0.12 0.38 0.05">
      <freejoint name="distractor_3"/>
      <geom name="cup_4" class="graspable" type="cylinder" size="0.0325 0.05" mass="0.10" rgba="0.90 0.75 0.15 1"/>
    </body>
  </worldbody>
</mujoco>
