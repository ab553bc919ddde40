<!--
  Splinted human index finger for in-situ identification (the seed's finger experiment after
  Hajian and Howe 1997): hand and forearm held, the interphalangeal joints splinted straight,
  only the metacarpophalangeal (MCP) joint flexes. One hinge; a flexor group (FDS, FDP) and an
  extensor group (EDC, EIP) as two testbed Hill muscles acting through constant moment arms
  (the actuator gear); passive joint stiffness and damping; gravity on. In the default
  posture (hand thumb up) the flexion axis is vertical, so gravity exerts no torque about it;
  humanarm.limb_spec(..., preset with posture="pronated") turns the hand palm-down.
  The muscles are testbed user actuators: they act only while humanarm.HillMuscleCallbacks is
  installed (see README.md). Sources of every number are in README.md.
-->
<mujoco model="human_finger">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81"/>

  <size nuser_actuator="3"/>

  <default>
    <default class="human_finger">
      <joint type="hinge" axis="0 0 1" stiffness="2" damping="0.032" springref="0"
             range="-0.5 1.57"/>
      <!-- Hill muscle: gainprm = F_max vmax af p reading [SRS: k delta tau_adapt tau_lag];
           dynprm = pole tau_act tau_deact tendon_law tendon_k act_update [reflex: n tau_d]
           0 tag; user = reflex gains (layout: humanarm/muscle.py) -->
      <general dyntype="user" gaintype="user" biastype="none" actdim="3" ctrlrange="0 1"/>
      <default class="visual">
        <geom type="capsule" contype="0" conaffinity="0" group="2" density="0"
              rgba="0.85 0.7 0.6 1"/>
      </default>
      <default class="muscle_site">
        <site size="0.002" group="3"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="metacarpus" childclass="human_finger">
      <geom name="metacarpal" class="visual" fromto="-0.07 0 0 -0.006 0 0" size="0.008"/>
      <site name="flexor_origin" class="muscle_site" pos="-0.06 0.011 0"/>
      <site name="extensor_origin" class="muscle_site" pos="-0.06 -0.008 0"/>
      <body name="finger">
        <!-- J = I_com + m d^2 = 0.0000194 + 0.016 * 0.04^2 = 4.5e-5 kg m^2 about the hinge -->
        <inertial pos="0.04 0 0" mass="0.016" diaginertia="0.000002 0.0000194 0.0000194"/>
        <joint name="mcp_flexion" class="human_finger"/>
        <geom name="proximal_phalanx" class="visual" fromto="0.006 0 0 0.043 0 0"
              size="0.0085"/>
        <geom name="middle_phalanx" class="visual" fromto="0.047 0 0 0.068 0 0"
              size="0.0075"/>
        <geom name="distal_phalanx" class="visual" fromto="0.072 0 0 0.086 0 0"
              size="0.0068"/>
        <site name="flexor_insertion" class="muscle_site" pos="0.015 0.009 0"/>
        <site name="extensor_insertion" class="muscle_site" pos="0.015 -0.008 0"/>
        <!-- fingertip pad, 0.09 m from the MCP: where the thimble couples -->
        <site name="contact" class="muscle_site" pos="0.09 0 0"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- torque applied about the MCP by the perturbing device (N m) -->
    <motor name="applied_torque" joint="mcp_flexion" gear="1" ctrlrange="-0.5 0.5"/>
    <general name="flexor" class="human_finger" joint="mcp_flexion" gear="0.011"
             gainprm="370 0.75 0.25 0.2 1"
             dynprm="77.6886987 0.01 0.04 0 40043.2900 0 0 0 0 4817"/>
    <general name="extensor" class="human_finger" joint="mcp_flexion" gear="-0.008"
             gainprm="90 0.68 0.25 0.2 1"
             dynprm="77.6886987 0.01 0.04 0 10101.0101 0 0 0 0 4817"/>
  </actuator>

  <sensor>
    <jointpos name="mcp_angle" joint="mcp_flexion"/>
    <jointvel name="mcp_velocity" joint="mcp_flexion"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0" act="0 0 0 0 0 0" ctrl="0 0 0"/>
  </keyframe>
</mujoco>
