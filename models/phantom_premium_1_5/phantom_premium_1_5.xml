<!--
  PHANToM Premium 1.5 haptic interface (Sensable / 3D Systems): three actuated joints and a
  passive three-axis thimble gimbal. Link lengths, masses and inertias after Cavusoglu, Feygin and
  Tendick (2002); motors, encoders and capstan ratios after the device and motor data sheets.
  README.md gives the source of every number and why the parallelogram is closed as it is.

  Device frame (site "origin", at the shoulder): x forward, y left, z up. Joint angles:
    q1 = yaw       base yaw about z
    q2 = shoulder  upper arm elevation above the horizontal
    q3 = elbow     forearm angle measured from the base (0 = forearm pointing down): the angle
                   of the drive link df, which the parallelogram copies onto the forearm
  Tip (site "thimble"): x = c1 (l1 c2 + l2 s3), y = s1 (l1 c2 + l2 s3), z = l1 s2 - l2 c3.
  The passive pins of the parallelogram (elbow_hinge = q3 - q2, rod_hinge = q2 - q3) are closed
  by the equality constraint "parallelogram"; set a pose with phantom.device.mjcf.set_joint_angles.
-->
<mujoco model="phantom_premium_1_5">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.0005" integrator="implicitfast"/>

  <default>
    <default class="phantom_premium_1_5">
      <joint type="hinge" axis="0 -1 0" damping="0" frictionloss="0" armature="0"
             solreflimit="0.001 1" solimplimit="0.99 0.999 0.001"/>
      <equality solref="0.001 1" solimp="0.99 0.999 0.0001"/>
      <motor ctrlrange="-0.129 0.129" forcerange="-0.129 0.129"/>
      <site size="0.004" group="4" rgba="1 0.3 0.3 1"/>
      <!-- q1, q2, q3: lumped capstan/motor friction and reflected rotor inertia (README.md) -->
      <default class="motor_joint">
        <joint damping="0.0005" frictionloss="0.01"/>
      </default>
      <!-- parallelogram pins: their friction is lumped into the motor joints -->
      <default class="passive_joint"/>
      <!-- thimble gimbal: free, with a little damping so an unloaded thimble does not spin -->
      <default class="gimbal_joint">
        <joint damping="1e-5"/>
      </default>
      <default class="visual">
        <geom type="capsule" contype="0" conaffinity="0" group="2" density="0"
              rgba="0.25 0.25 0.28 1"/>
      </default>
      <!-- the device never collides with itself (contype 0) but can be touched (conaffinity 1) -->
      <default class="collision">
        <geom type="capsule" contype="0" conaffinity="1" group="3" density="0"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="phantom_premium_1_5">
      <geom name="base_visual" class="visual" type="box" size="0.08 0.09 0.06" pos="-0.03 0 0.06"
            rgba="0.15 0.15 0.17 1"/>
      <geom name="base_collision" class="collision" type="box" size="0.08 0.09 0.06"
            pos="-0.03 0 0.06"/>
      <site name="origin" pos="0 0 0.2"/>
      <body name="turret" pos="0 0 0.2">
        <!-- rotating base: 11.87e-4 kg m^2 about the yaw axis (Cavusoglu 2002); the mass and the
             transverse inertias do not enter the dynamics (fixed axis through the COM) -->
        <inertial pos="0 0 0" mass="0.3616" diaginertia="6e-4 6e-4 11.87e-4"/>
        <joint name="yaw" class="motor_joint" axis="0 0 1" range="-1.57079633 1.57079633"
               armature="1.821967e-4"/>
        <geom class="visual" type="cylinder" fromto="0 0 -0.08 0 0 -0.03" size="0.05"/>
        <geom class="visual" type="cylinder" fromto="0 -0.03 0 0 0.045 0" size="0.018"/>

        <!-- link be: upper arm with its capstan sector and counterweight; COM at l5 = -0.0368 m
             along the arm; Cavusoglu's inertia about the shoulder, shifted here to the COM -->
        <body name="upper_arm">
          <inertial pos="-0.0368 0 0" mass="0.2359"
                    diaginertia="0.591e-4 7.89534784e-4 7.30534784e-4"/>
          <joint name="shoulder" class="motor_joint" range="-2.16420827 2.07694181"
                 armature="1.292032e-4"/>
          <geom class="visual" fromto="0 0 0 0.215 0 0" size="0.007" rgba="0.55 0.55 0.6 1"/>
          <geom class="visual" type="box" pos="-0.045 0 0" size="0.02 0.004 0.035"/>
          <geom class="collision" fromto="0 0 0 0.215 0 0" size="0.007"/>

          <!-- link a: forearm, a uniform rod of length l2 = 0.170 m, COM at its middle -->
          <body name="forearm" pos="0.215 0 0">
            <inertial pos="0 0 -0.085" mass="0.0202" diaginertia="0.4864e-4 0.4864e-4 0.001843e-4"/>
            <!-- q3 - q2; its range is the parallelogram limit -65 deg <= q3 - q2 <= 55 deg -->
            <joint name="elbow_hinge" class="passive_joint" range="-1.13446401 0.95993109"/>
            <geom class="visual" fromto="0 0 0 0 0 -0.158" size="0.005" rgba="0.55 0.55 0.6 1"/>
            <geom class="collision" fromto="0 0 0 0 0 -0.158" size="0.005"/>
            <site name="rod_pin" pos="0 0 -0.0325"/>

            <!-- passive gimbal: three axes meeting at the finger pad point (site thimble) -->
            <body name="gimbal_yoke" pos="0 0 -0.17">
              <inertial pos="0 0 0" mass="0.005" diaginertia="8e-7 8e-7 5e-7"/>
              <joint name="gimbal_roll" class="gimbal_joint" axis="0 0 1"/>
              <geom class="visual" type="box" pos="0 0 0.014" size="0.006 0.006 0.003"
                    rgba="0.55 0.55 0.6 1"/>
              <body name="gimbal_ring">
                <inertial pos="0 0 0" mass="0.004" diaginertia="3e-7 3e-7 5.5e-7"/>
                <joint name="gimbal_pitch" class="gimbal_joint" axis="0 1 0"/>
                <geom class="visual" type="cylinder" fromto="0 -0.0015 0 0 0.0015 0" size="0.014"
                      rgba="0.7 0.7 0.72 0.5"/>
                <body name="thimble">
                  <inertial pos="0 0 0" mass="0.003" diaginertia="2e-7 2e-7 1.5e-7"/>
                  <joint name="gimbal_yaw" class="gimbal_joint" axis="1 0 0"/>
                  <geom class="visual" type="cylinder" fromto="-0.012 0 0 0.006 0 0" size="0.009"
                        rgba="0.85 0.75 0.35 1"/>
                  <site name="thimble" pos="0 0 0" size="0.003" group="2"/>
                </body>
              </body>
            </body>
          </body>
        </body>

        <!-- link df: elbow drive crank (length l3 = 0.0325 m) with its capstan sector and
             counterweight, driven by motor 3 about the shoulder axis; COM at l6 = 0.0527 m
             opposite the crank; Cavusoglu's inertia about the shoulder, shifted to the COM -->
        <body name="elbow_drive">
          <inertial pos="0 0 0.0527" mass="0.1906"
                    diaginertia="1.18848526e-4 1.81648526e-4 0.629e-4"/>
          <joint name="elbow" class="motor_joint" range="-0.50614548 3.73500460"
                 armature="1.292032e-4"/>
          <geom class="visual" fromto="0 0.012 0 0 0.012 -0.0325" size="0.005"/>
          <geom class="visual" type="cylinder" fromto="0 0.004 0.0527 0 0.02 0.0527" size="0.016"/>

          <!-- link c: rod of length l1 = 0.215 m parallel to the upper arm, closing the
               parallelogram at the forearm 0.0325 m below the elbow -->
          <body name="rod" pos="0 0 -0.0325">
            <inertial pos="0.1075 0 0" mass="0.0249" diaginertia="0.0051e-4 0.959e-4 0.959e-4"/>
            <!-- q2 - q3; the same limit, so the linkage cannot fold into its crossed branch -->
            <joint name="rod_hinge" class="passive_joint" range="-0.95993109 1.13446401"/>
            <geom class="visual" fromto="0 0.012 0 0.215 0.012 0" size="0.003"/>
            <site name="rod_end" pos="0.215 0 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <equality>
    <connect name="parallelogram" class="phantom_premium_1_5" site1="rod_end" site2="rod_pin"/>
  </equality>

  <actuator>
    <!-- ctrl = motor torque (N m), Maxon RE25 stall torque 0.129 N m; gear = capstan ratio -->
    <motor name="yaw" class="phantom_premium_1_5" joint="yaw" gear="13.3"/>
    <motor name="shoulder" class="phantom_premium_1_5" joint="shoulder" gear="11.2"/>
    <motor name="elbow" class="phantom_premium_1_5" joint="elbow" gear="11.2"/>
  </actuator>

  <sensor>
    <jointpos name="q1" joint="yaw"/>
    <jointpos name="q2" joint="shoulder"/>
    <jointpos name="q3" joint="elbow"/>
    <framepos name="tip" objtype="site" objname="thimble" reftype="site" refname="origin"/>
  </sensor>

  <keyframe>
    <!-- nominal position: upper arm horizontal, forearm vertical (orthogonal links) -->
    <key name="home" qpos="0 0 0 0 0 0 0 0" ctrl="0 0 0"/>
  </keyframe>
</mujoco>
