<!--
  Barrett BH8-262 hand, palm up, built from primitives (there is no public
  model). Units: metres, degrees. The palm's top face is at z = 0, its centre
  at the origin. Numbers and sources: docs/bh262_model.md.

  Top view (world x right, y up; the overhead camera's image y is -world y):
    F3 is fixed, its knuckle 50 mm out on +x, closing towards the centre.
    F1 and F2 turn about vertical spread axes 25 mm from the centre
    (F1 at y = -25 mm, F2 at y = +25 mm); their knuckles sit 50 mm out along
    the spread direction, so each finger moves on a line through its own
    pivot. F1_spread = -phi, F2_spread = +phi (world, counter-clockwise),
    i.e. F1 at image angle theta_c + phi, F2 at theta_c - phi.
  Each finger: proximal link 70 mm (joint 0-140 deg, 0 = straight up),
  distal link 55 mm coupled at 1/3 of the proximal angle, a capsule of
  radius 10 mm whose side pushes the object.
-->
<mujoco model="bh262">
  <compiler angle="degree" autolimits="true"/>
  <default>
    <default class="bh">
      <geom type="capsule" rgba="0.22 0.23 0.26 1" contype="1" conaffinity="0" friction="1 0.005 0.0001"
            solref="0.004 1" density="1200"/>
      <joint damping="0.8" armature="0.002"/>
      <default class="prox">
        <joint type="hinge" axis="0 -1 0" range="0 140"/>
        <geom fromto="0 0 0 0 0 0.07" size="0.0095"/>
      </default>
      <default class="dist">
        <joint type="hinge" axis="0 -1 0" range="0 48"/>
        <geom fromto="0 0 0 0 0 0.055" size="0.010" rgba="0.30 0.31 0.35 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="hand" childclass="bh">
      <joint name="yaw" type="hinge" axis="0 0 1" range="-185 185" damping="2.0" armature="0.01"/>
      <geom name="palm" type="cylinder" size="0.06 0.015" pos="0 0 -0.015" rgba="0.16 0.16 0.18 1" contype="0"/>

      <body name="F3_base" pos="0.05 0 0">
        <geom name="F3_knuckle" type="box" size="0.012 0.014 0.008" pos="0 0 0.008" contype="0"/>
        <body name="F3_proximal" pos="0 0 0.016">
          <joint name="F3_prox" class="prox"/>
          <geom name="F3_prox_geom" class="prox"/>
          <body name="F3_distal" pos="0 0 0.07">
            <joint name="F3_dist" class="dist"/>
            <geom name="F3_tip" class="dist"/>
          </body>
        </body>
      </body>

      <body name="F1_pivot" pos="0 -0.025 0">
        <joint name="F1_spread" type="hinge" axis="0 0 1" range="-180 0" damping="1.0"/>
        <geom name="F1_link" type="box" size="0.025 0.008 0.006" pos="0.025 0 0.006" contype="0"/>
        <body name="F1_base" pos="0.05 0 0">
          <geom name="F1_knuckle" type="box" size="0.012 0.014 0.008" pos="0 0 0.008" contype="0"/>
          <body name="F1_proximal" pos="0 0 0.016">
            <joint name="F1_prox" class="prox"/>
            <geom name="F1_prox_geom" class="prox"/>
            <body name="F1_distal" pos="0 0 0.07">
              <joint name="F1_dist" class="dist"/>
              <geom name="F1_tip" class="dist"/>
            </body>
          </body>
        </body>
      </body>

      <body name="F2_pivot" pos="0 0.025 0">
        <joint name="F2_spread" type="hinge" axis="0 0 1" range="0 180" damping="1.0"/>
        <geom name="F2_link" type="box" size="0.025 0.008 0.006" pos="0.025 0 0.006" contype="0"/>
        <body name="F2_base" pos="0.05 0 0">
          <geom name="F2_knuckle" type="box" size="0.012 0.014 0.008" pos="0 0 0.008" contype="0"/>
          <body name="F2_proximal" pos="0 0 0.016">
            <joint name="F2_prox" class="prox"/>
            <geom name="F2_prox_geom" class="prox"/>
            <body name="F2_distal" pos="0 0 0.07">
              <joint name="F2_dist" class="dist"/>
              <geom name="F2_tip" class="dist"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <equality>
    <joint name="F1_couple" joint1="F1_dist" joint2="F1_prox" polycoef="0 0.3333 0 0 0" solref="0.005 1"/>
    <joint name="F2_couple" joint1="F2_dist" joint2="F2_prox" polycoef="0 0.3333 0 0 0" solref="0.005 1"/>
    <joint name="F3_couple" joint1="F3_dist" joint2="F3_prox" polycoef="0 0.3333 0 0 0" solref="0.005 1"/>
    <joint name="spread_couple" joint1="F2_spread" joint2="F1_spread" polycoef="0 -1 0 0 0" solref="0.005 1"/>
  </equality>

  <actuator>
    <position name="yaw" joint="yaw" kp="60" kv="4" forcerange="-20 20" ctrlrange="-3.23 3.23"/>
    <position name="spread" joint="F2_spread" kp="40" kv="2" forcerange="-10 10" ctrlrange="0 3.1416"/>
    <position name="F1" joint="F1_prox" kp="40" kv="0.5" forcerange="-3 3" ctrlrange="0 2.4435"/>
    <position name="F2" joint="F2_prox" kp="40" kv="0.5" forcerange="-3 3" ctrlrange="0 2.4435"/>
    <position name="F3" joint="F3_prox" kp="40" kv="0.5" forcerange="-3 3" ctrlrange="0 2.4435"/>
  </actuator>
</mujoco>
