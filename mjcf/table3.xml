<mujoco model="skidder_table3_13dof_bonded">
  <compiler angle="radian" inertiafromgeom="false"/>

  <option timestep="0.001" tolerance="1e-14" integrator="implicitfast" iterations="50"/>

  <size nkey="1"/>

  <worldbody>
    <geom name="ground" size="0 0 1" type="plane" contype="0" condim="1" solref="0.004" solimp="0.8 0.8" rgba="0.45 0.4 0.3 1"/>
    <body name="carriage" pos="0 0 1.6">
      <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>
      <joint name="carriage_x" type="slide" armature="1e+10" axis="1 0 0"/>
      <body name="sprung">
        <inertial pos="0 0 0" mass="8016" diaginertia="10495 11264.2 11264.2"/>
        <joint name="sprung_z" type="slide" springref="0.136617"/>
        <joint name="sprung_y" type="slide" axis="0 1 0"/>
        <joint name="sprung_pitch" springref="0.0539985" axis="0 1 0"/>
        <joint name="sprung_roll" axis="1 0 0"/>
        <geom size="1.865 0.66 0.25" pos="-0.335 0 0" type="box" contype="0" conaffinity="0" group="1" rgba="0.85 0.65 0.1 1"/>
        <geom size="0.8 0.6 0.05" pos="0.3 0 0.3" type="box" contype="0" conaffinity="0" group="1" rgba="0.3 0.3 0.35 1"/>
        <geom size="0.1 1.81" pos="1.23 0 -0.8" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.6 0.6 0.6 1"/>
        <site name="seat" pos="0.291 0 0.75"/>
        <site name="acc_rear_left" pos="-0.3 0.5 0.3"/>
        <site name="acc_under_seat" pos="0.291 0 0.3"/>
        <site name="acc_front_left" pos="0.9 0.5 0.3"/>
        <site name="acc_front_right" pos="0.9 -0.5 0.3"/>
        <site name="cab" pos="0.291 0 0.3"/>
        <site name="bush4s_sprung" pos="-1.9 0.5 -0.5"/>
        <site name="tire1_attach" pos="1.23 -1.81 -1.6"/>
        <site name="tire2_attach" pos="1.23 1.81 -1.6"/>
        <body name="link_right" pos="-1.9 -0.58 -0.5">
          <inertial pos="0 0 0" mass="42.6" diaginertia="3500 1750 1750"/>
          <joint name="bush3s_z" type="slide" stiffness="185000" springref="-0.0835191" damping="4000" pos="0 0.08 0"/>
          <joint name="bush3s_y" type="slide" stiffness="185000" damping="4000" pos="0 0.08 0" axis="0 1 0"/>
          <joint name="bush3s_t" stiffness="125000" springref="0.0100224" damping="3500" pos="0 0.08 0" axis="1 0 0"/>
          <geom size="0.05 0.08 0.05" type="box" contype="0" conaffinity="0" group="1" rgba="0.2 0.4 0.8 1"/>
          <body name="axle" pos="0 0.58 -0.3">
            <inertial pos="0 0 0" mass="1500" diaginertia="1215 607.5 607.5"/>
            <joint name="bush3u_z" type="slide" stiffness="185000" springref="-0.085778" damping="4000" pos="0 -0.66 0.3"/>
            <joint name="bush3u_y" type="slide" stiffness="185000" damping="4000" pos="0 -0.66 0.3" axis="0 1 0"/>
            <joint name="bush3u_t" stiffness="125000" springref="-0.0100224" damping="3500" pos="0 -0.66 0.3" axis="1 0 0"/>
            <geom size="0.1 1.81" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.6 0.6 0.6 1"/>
            <site name="tire3_attach" pos="0 -1.81 -0.8"/>
            <site name="tire4_attach" pos="0 1.81 -0.8"/>
            <body name="link_left" pos="0 0.58 0.3">
              <inertial pos="0 0 0" mass="42.6" diaginertia="3500 1750 1750"/>
              <joint name="bush4u_z" type="slide" stiffness="185000" springref="0.085778" damping="4000" pos="0 0.08 0"/>
              <joint name="bush4u_y" type="slide" stiffness="185000" damping="4000" pos="0 0.08 0" axis="0 1 0"/>
              <joint name="bush4u_t" stiffness="125000" springref="-0.0100224" damping="3500" pos="0 0.08 0" axis="1 0 0"/>
              <geom size="0.05 0.08 0.05" type="box" contype="0" conaffinity="0" group="1" rgba="0.2 0.4 0.8 1"/>
              <site name="bush4s_link" pos="0 -0.08 0"/>
            </body>
          </body>
        </body>
      </body>
      <body name="tire1" pos="1.23 -1.81 -1.57">
        <inertial pos="0 0 0" mass="20" diaginertia="0.1 0.1 0.1"/>
        <joint name="tire1_z" type="slide" armature="1e+12"/>
        <geom name="tire1_sphere" size="0.03" contype="0" conaffinity="0" condim="1" solref="0.004" solimp="0.8 0.8" rgba="0.1 0.1 0.1 1"/>
        <geom size="0.8 0.25" pos="0 0 0.77" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.15 0.15 0.15 0.6"/>
        <site name="tire1_touch" size="0.06"/>
        <site name="tire1_ground" pos="0 0 -0.03"/>
      </body>
      <body name="tire2" pos="1.23 1.81 -1.57">
        <inertial pos="0 0 0" mass="20" diaginertia="0.1 0.1 0.1"/>
        <joint name="tire2_z" type="slide" armature="1e+12"/>
        <geom name="tire2_sphere" size="0.03" contype="0" conaffinity="0" condim="1" solref="0.004" solimp="0.8 0.8" rgba="0.1 0.1 0.1 1"/>
        <geom size="0.8 0.25" pos="0 0 0.77" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.15 0.15 0.15 0.6"/>
        <site name="tire2_touch" size="0.06"/>
        <site name="tire2_ground" pos="0 0 -0.03"/>
      </body>
      <body name="tire3" pos="-1.9 -1.81 -1.57">
        <inertial pos="0 0 0" mass="20" diaginertia="0.1 0.1 0.1"/>
        <joint name="tire3_z" type="slide" armature="1e+12"/>
        <geom name="tire3_sphere" size="0.03" contype="0" conaffinity="0" condim="1" solref="0.004" solimp="0.8 0.8" rgba="0.1 0.1 0.1 1"/>
        <geom size="0.8 0.25" pos="0 0 0.77" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.15 0.15 0.15 0.6"/>
        <site name="tire3_touch" size="0.06"/>
        <site name="tire3_ground" pos="0 0 -0.03"/>
      </body>
      <body name="tire4" pos="-1.9 1.81 -1.57">
        <inertial pos="0 0 0" mass="20" diaginertia="0.1 0.1 0.1"/>
        <joint name="tire4_z" type="slide" armature="1e+12"/>
        <geom name="tire4_sphere" size="0.03" contype="0" conaffinity="0" condim="1" solref="0.004" solimp="0.8 0.8" rgba="0.1 0.1 0.1 1"/>
        <geom size="0.8 0.25" pos="0 0 0.77" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.15 0.15 0.15 0.6"/>
        <site name="tire4_touch" size="0.06"/>
        <site name="tire4_ground" pos="0 0 -0.03"/>
      </body>
    </body>
  </worldbody>

  <tendon>
    <fixed name="bush4s_z" stiffness="185000" damping="4000" springlength="-0.0835191">
      <joint joint="bush3s_z" coef="1"/>
      <joint joint="bush3s_t" coef="1"/>
      <joint joint="bush3u_z" coef="1"/>
      <joint joint="bush3u_t" coef="1.16"/>
      <joint joint="bush4u_z" coef="1"/>
      <joint joint="bush4u_t" coef="-0.16"/>
    </fixed>
    <fixed name="bush4s_y" stiffness="185000" damping="4000" springlength="1.13685e-18">
      <joint joint="bush3s_y" coef="1"/>
      <joint joint="bush3u_y" coef="1"/>
      <joint joint="bush4u_y" coef="1"/>
    </fixed>
    <fixed name="bush4s_t" stiffness="125000" damping="3500" springlength="-0.0100224">
      <joint joint="bush3s_t" coef="1"/>
      <joint joint="bush3u_t" coef="1"/>
      <joint joint="bush4u_t" coef="1"/>
    </fixed>
    <fixed name="tire1" stiffness="340000" damping="1935" springlength="0.0701984">
      <joint joint="sprung_z" coef="1"/>
      <joint joint="sprung_pitch" coef="-1.23"/>
      <joint joint="sprung_roll" coef="-1.81"/>
      <joint joint="tire1_z" coef="-1"/>
    </fixed>
    <fixed name="tire2" stiffness="340000" damping="1935" springlength="0.0701984">
      <joint joint="sprung_z" coef="1"/>
      <joint joint="sprung_pitch" coef="-1.23"/>
      <joint joint="sprung_roll" coef="1.81"/>
      <joint joint="tire2_z" coef="-1"/>
    </fixed>
    <fixed name="tire3" stiffness="340000" damping="1935" springlength="0.0683131">
      <joint joint="sprung_z" coef="1"/>
      <joint joint="sprung_pitch" coef="1.9"/>
      <joint joint="sprung_roll" coef="-1.81"/>
      <joint joint="bush3s_z" coef="1"/>
      <joint joint="bush3s_t" coef="-1.31"/>
      <joint joint="bush3u_z" coef="1"/>
      <joint joint="bush3u_t" coef="-1.15"/>
      <joint joint="tire3_z" coef="-1"/>
    </fixed>
    <fixed name="tire4" stiffness="340000" damping="1935" springlength="0.0683131">
      <joint joint="sprung_z" coef="1"/>
      <joint joint="sprung_pitch" coef="1.9"/>
      <joint joint="sprung_roll" coef="1.81"/>
      <joint joint="bush3s_z" coef="1"/>
      <joint joint="bush3s_t" coef="2.31"/>
      <joint joint="bush3u_z" coef="1"/>
      <joint joint="bush3u_t" coef="2.47"/>
      <joint joint="tire4_z" coef="-1"/>
    </fixed>
    <fixed name="tire1_y" stiffness="256200" damping="1800" springlength="-3.72606e-19">
      <joint joint="sprung_y" coef="1"/>
      <joint joint="sprung_roll" coef="1.6"/>
    </fixed>
    <fixed name="tire2_y" stiffness="256200" damping="1800" springlength="-3.72606e-19">
      <joint joint="sprung_y" coef="1"/>
      <joint joint="sprung_roll" coef="1.6"/>
    </fixed>
    <fixed name="tire3_y" stiffness="316200" damping="1800" springlength="-5.20417e-18">
      <joint joint="sprung_y" coef="1"/>
      <joint joint="sprung_roll" coef="1.6"/>
      <joint joint="bush3s_y" coef="1"/>
      <joint joint="bush3s_t" coef="1.1"/>
      <joint joint="bush3u_y" coef="1"/>
      <joint joint="bush3u_t" coef="1.1"/>
    </fixed>
    <fixed name="tire4_y" stiffness="316200" damping="1800" springlength="-5.20417e-18">
      <joint joint="sprung_y" coef="1"/>
      <joint joint="sprung_roll" coef="1.6"/>
      <joint joint="bush3s_y" coef="1"/>
      <joint joint="bush3s_t" coef="1.1"/>
      <joint joint="bush3u_y" coef="1"/>
      <joint joint="bush3u_t" coef="1.1"/>
    </fixed>
  </tendon>

  <actuator>
    <general name="ground1" joint="tire1_z" biastype="affine" gainprm="1e+12" biasprm="24063.6 -9.8696e+12"/>
    <general name="ground2" joint="tire2_z" biastype="affine" gainprm="1e+12" biasprm="24063.6 -9.8696e+12"/>
    <general name="ground3" joint="tire3_z" biastype="affine" gainprm="1e+12" biasprm="23422.6 -9.8696e+12"/>
    <general name="ground4" joint="tire4_z" biastype="affine" gainprm="1e+12" biasprm="23422.6 -9.8696e+12"/>
  </actuator>

  <sensor>
    <accelerometer site="seat" name="seat_acc"/>
    <accelerometer site="acc_rear_left" name="acc_rear_left"/>
    <accelerometer site="acc_under_seat" name="acc_under_seat"/>
    <accelerometer site="acc_front_left" name="acc_front_left"/>
    <accelerometer site="acc_front_right" name="acc_front_right"/>
    <frameangacc objtype="site" objname="cab" name="cab_angacc"/>
    <gyro site="cab" name="cab_gyro"/>
    <touch site="tire1_touch" name="tire1_touch"/>

    <tendonpos tendon="tire1" name="tire1_defl"/>

    <tendonvel tendon="tire1" name="tire1_defl_rate"/>
    <framepos objtype="site" objname="tire1_ground" name="path1"/>
    <touch site="tire2_touch" name="tire2_touch"/>

    <tendonpos tendon="tire2" name="tire2_defl"/>

    <tendonvel tendon="tire2" name="tire2_defl_rate"/>
    <framepos objtype="site" objname="tire2_ground" name="path2"/>
    <touch site="tire3_touch" name="tire3_touch"/>

    <tendonpos tendon="tire3" name="tire3_defl"/>

    <tendonvel tendon="tire3" name="tire3_defl_rate"/>
    <framepos objtype="site" objname="tire3_ground" name="path3"/>
    <touch site="tire4_touch" name="tire4_touch"/>

    <tendonpos tendon="tire4" name="tire4_defl"/>

    <tendonvel tendon="tire4" name="tire4_defl_rate"/>
    <framepos objtype="site" objname="tire4_ground" name="path4"/>
    <jointvel joint="carriage_x" name="carriage_v"/>
    <framepos objtype="xbody" objname="carriage" name="kin_pos_carriage"/>
    <framequat objtype="xbody" objname="carriage" name="kin_quat_carriage"/>
    <framepos objtype="xbody" objname="sprung" name="kin_pos_sprung"/>
    <framequat objtype="xbody" objname="sprung" name="kin_quat_sprung"/>
    <framepos objtype="xbody" objname="link_right" name="kin_pos_link_right"/>
    <framequat objtype="xbody" objname="link_right" name="kin_quat_link_right"/>
    <framepos objtype="xbody" objname="axle" name="kin_pos_axle"/>
    <framequat objtype="xbody" objname="axle" name="kin_quat_axle"/>
    <framepos objtype="xbody" objname="link_left" name="kin_pos_link_left"/>
    <framequat objtype="xbody" objname="link_left" name="kin_quat_link_left"/>
    <framepos objtype="xbody" objname="tire1" name="kin_pos_tire1"/>
    <framequat objtype="xbody" objname="tire1" name="kin_quat_tire1"/>
    <framepos objtype="xbody" objname="tire2" name="kin_pos_tire2"/>
    <framequat objtype="xbody" objname="tire2" name="kin_quat_tire2"/>
    <framepos objtype="xbody" objname="tire3" name="kin_pos_tire3"/>
    <framequat objtype="xbody" objname="tire3" name="kin_quat_tire3"/>
    <framepos objtype="xbody" objname="tire4" name="kin_pos_tire4"/>
    <framequat objtype="xbody" objname="tire4" name="kin_quat_tire4"/>
    <framepos objtype="geom" objname="tire1_sphere" name="kin_centre1"/>
    <framepos objtype="geom" objname="tire2_sphere" name="kin_centre2"/>
    <framepos objtype="geom" objname="tire3_sphere" name="kin_centre3"/>
    <framepos objtype="geom" objname="tire4_sphere" name="kin_centre4"/>
    <framezaxis objtype="body" objname="world" reftype="site" refname="seat" name="kin_worldz_site_seat"/>
    <framezaxis objtype="body" objname="world" reftype="site" refname="acc_rear_left" name="kin_worldz_site_acc_rear_left"/>
    <framezaxis objtype="body" objname="world" reftype="site" refname="acc_under_seat" name="kin_worldz_site_acc_under_seat"/>
    <framezaxis objtype="body" objname="world" reftype="site" refname="acc_front_left" name="kin_worldz_site_acc_front_left"/>
    <framezaxis objtype="body" objname="world" reftype="site" refname="acc_front_right" name="kin_worldz_site_acc_front_right"/>
  </sensor>

  <keyframe>
    <key name="design" qvel="1.38889 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
