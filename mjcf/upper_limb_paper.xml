<!--
  limbsim: three-segment right upper limb (arm, forearm, hand), paper routing: origin, insertion and one bisector special point per crossed joint (Valdmanova & Cechova 2013, Sec. 2.3).
  Written by limbsim/models/paper_arm/mjcf_writer.py (python -m limbsim.models.paper_arm.mjcf_writer); do not edit by hand.
  Frames and signs (SI units, radians):
    world: origin at the H-point (mid-point of the hip joint centres); X ventral, Y mediolateral
      (to the body's left: this is a right arm, so +Y points medially), Z cranial.
    shoulder_frame: the fixed frame (thorax and scapula) at the right glenohumeral centre,
      (-0.034, -0.17, 0.525) m from the H-point (standing; mean of the Rajagopal 2016 and Hamner 2010
      OpenSim full-body models).
    arm, forearm, hand: origin at the proximal joint centre, axes parallel to the world in the
      initial posture (arm hanging, forearm supinated: palm forward).
    shoulder, elbow, wrist: hinges about -Y, so a positive angle is flexion (arm and forearm
      forward and up, palmar flexion of the hand). Each angle is relative to the parent segment.
      The anatomical elbow turns about the reference's elbow flexion axis instead, 3.5 deg off -Y,
      and the anatomical wrist with the forearm supinated about the reference's radiocarpal and
      midcarpal flexion axes, within 12 deg of -Y.
  Anatomy: joint centres, masses, muscle strings, via points, wrapping surfaces and Fmax from the
    MoBL-ARMS model, 50th-percentile male (Holzbaur, Murray, Delp 2005, Ann Biomed Eng 33:829-840;
    Saul et al. 2015, Comput Methods Biomech Biomed Engin 18:1445-1458). Its terms of use are
    stated in the README. Centres of mass mid-way along each segment (the paper, Sec. 2.4); the
    reference model's COM positions are kept in <custom> and chosen with com="reference" in
    limbsim.load_model.
  Hand end point: the head of the third metacarpal (MCP3), 0.0815 m from the wrist centre.
  Anatomical wrist: proximal_row turns through half the wrist angle about the radiocarpal
    centre (wrist_bisector), the hand through the other half about the midcarpal centre
    (wrist, minus wrist_midcarpal = half of it); qpos of "wrist" is the hand's flexion.
-->
<mujoco model="limbsim_upper_limb_paper">
  <compiler angle="radian" autolimits="true"/>
  <option gravity="0 0 -9.81" timestep="0.002">
    <flag contact="disable"/>
  </option>
  <size memory="2M"/>
  <visual>
    <global offwidth="1280" offheight="960"/>
  </visual>
  <custom>
    <numeric name="gh_from_h_point" data="-0.034 -0.17 0.525"/>
    <numeric name="reference_com_arm" data="0.0181 0.0127 -0.1401"/>
    <numeric name="reference_com_forearm" data="0.014 -0.0263 -0.1129"/>
    <numeric name="reference_com_hand" data="0.0066578 -0.006859 -0.056724"/>
    <numeric name="tendon_slack_length_BIClong" data="0.238898"/>
    <numeric name="tendon_slack_length_BICshort" data="0.216819"/>
    <numeric name="tendon_slack_length_BRA" data="0.071739"/>
    <numeric name="tendon_slack_length_BRD" data="0.180543"/>
    <numeric name="tendon_slack_length_TRIlong" data="0.137856"/>
    <numeric name="tendon_slack_length_TRIlat" data="0.083406"/>
    <numeric name="tendon_slack_length_TRImed" data="0.077321"/>
    <numeric name="tendon_slack_length_ANC" data="0.024678"/>
    <numeric name="tendon_slack_length_PT" data="0.099452"/>
    <numeric name="tendon_slack_length_ECRL" data="0.261407"/>
    <numeric name="tendon_slack_length_ECRB" data="0.216276"/>
    <numeric name="tendon_slack_length_EDCL" data="0.273486"/>
    <numeric name="tendon_slack_length_EDCR" data="0.289603"/>
    <numeric name="tendon_slack_length_EDCM" data="0.276196"/>
    <numeric name="tendon_slack_length_EDCI" data="0.287053"/>
    <numeric name="tendon_slack_length_ECU" data="0.219232"/>
    <numeric name="tendon_slack_length_FCU" data="0.272934"/>
    <numeric name="tendon_slack_length_FCR" data="0.251101"/>
    <numeric name="tendon_slack_length_FPL" data="0.186313"/>
    <numeric name="tendon_slack_length_FDSL" data="0.320621"/>
    <numeric name="tendon_slack_length_FDSR" data="0.303786"/>
    <numeric name="tendon_slack_length_FDSM" data="0.259944"/>
    <numeric name="tendon_slack_length_FDSI" data="0.248759"/>
  </custom>
  <default>
    <joint type="hinge" axis="0 -1 0" limited="true" damping="0.5"/>
    <geom contype="0" conaffinity="0"/>
    <site size="0.003" rgba="0.5 0.5 0.5 1"/>
    <default class="bone">
      <geom type="capsule" size="0.012" rgba="0.85 0.82 0.75 1"/>
    </default>
    <default class="wrap">
      <geom rgba="0.6 0.6 0.9 0.3" group="3"/>
    </default>
    <default class="path">
      <site size="0.002" rgba="0.45 0.45 0.45 1"/>
    </default>
    <default class="side">
      <site size="0.001" rgba="0.2 0.2 0.9 1" group="3"/>
    </default>
    <default class="joint_site">
      <site size="0.006" rgba="0 0 0 1"/>
    </default>
    <default class="bisector">
      <joint damping="0" armature="0.0001"/>
    </default>
    <default class="muscle">
      <tendon width="0.0015" rgba="0.55 0.55 0.55 1"/>
    </default>
  </default>
  <worldbody>
    <light name="key" pos="0.6 -1.5 1.5" dir="-0.3 1 -0.6" directional="true"/>
    <camera name="sagittal" pos="0.25 -2.2 0.3" xyaxes="1 0 0 0 0 1" fovy="32"/>
    <site name="h_point" type="box" size="0.01 0.01 0.01" rgba="0.5 0.5 0.5 1"/>
    <body name="shoulder_frame" pos="-0.034 -0.17 0.525">
      <site name="shoulder_centre" class="joint_site"/>
      <site name="BIClong_origin" pos="-0.02168 0.02205 0.01047" class="path"/>
      <site name="BICshort_origin" pos="0.02223 0.03525 -0.00531" class="path"/>
      <site name="TRIlong_origin" pos="-0.0361 0.02277 -0.00673" class="path"/>
      <body name="shoulder_bisector" pos="0 0 0">
        <inertial pos="0 0 0" mass="1e-06" diaginertia="1e-10 1e-10 1e-10"/>
        <joint name="shoulder_bisector" class="bisector" range="-0.523598775598 1.57079632679"/>
        <site name="BIClong_shoulder_special" pos="-0.0206221 0.0211045 0" class="path"/>
      </body>
      <body name="arm">
        <inertial pos="0.003055 0.00615 -0.1452" mass="1.9976" diaginertia="0.0175059 0.0175059 0.00175059"/>
        <joint name="shoulder" range="-1.0471975512 3.14159265359"/>
        <geom name="arm_bone" class="bone" fromto="0 0 0 0.00611 0.0123 -0.2904"/>
        <site name="arm_com" pos="0.003055 0.00615 -0.1452"/>
        <site name="BRA_origin" pos="0.0068 0.0036 -0.1739" class="path"/>
        <site name="BRD_origin" pos="-0.0098 -0.00223 -0.19963" class="path"/>
        <site name="TRIlat_origin" pos="-0.00599 -0.00428 -0.12646" class="path"/>
        <site name="TRImed_origin" pos="-0.00838 0.00906 -0.13695" class="path"/>
        <site name="ANC_origin" pos="-0.00744 -0.00979 -0.28359" class="path"/>
        <site name="PT_origin" pos="0.0036 0.0365 -0.2759" class="path"/>
        <site name="ECRL_origin" pos="-0.0073 -0.0091 -0.2609" class="path"/>
        <site name="ECRB_origin" pos="0.01349 -0.01698 -0.29048" class="path"/>
        <site name="EDCL_origin" pos="-0.0004 -0.0187 -0.28831" class="path"/>
        <site name="EDCR_origin" pos="-0.00156 -0.01782 -0.28936" class="path"/>
        <site name="EDCM_origin" pos="0.00051 -0.01949 -0.28984" class="path"/>
        <site name="EDCI_origin" pos="0.00065 -0.01869 -0.28898" class="path"/>
        <site name="ECU_origin" pos="0.00083 -0.0188 -0.28955" class="path"/>
        <site name="FCU_origin" pos="0.00219 0.0388 -0.2774" class="path"/>
        <site name="FCR_origin" pos="0.00758 0.03705 -0.27806" class="path"/>
        <site name="FDSL_origin" pos="0.00421 0.03864 -0.27598" class="path"/>
        <site name="FDSR_origin" pos="0.00479 0.03731 -0.2788" class="path"/>
        <body name="elbow_bisector" pos="0.00611 0.0123 -0.2904">
          <inertial pos="0 0 0" mass="1e-06" diaginertia="1e-10 1e-10 1e-10"/>
          <joint name="elbow_bisector" class="bisector" range="0 1.308996939"/>
          <site name="BIClong_elbow_special" pos="0.00261057 -0.0174201 0" class="path"/>
          <site name="BICshort_elbow_special" pos="0.00875082 -0.015298 0" class="path"/>
          <site name="BRA_elbow_special" pos="-0.00254611 -0.00222778 0" class="path"/>
          <site name="BRD_elbow_special" pos="-0.00898245 -0.0344414 0" class="path"/>
          <site name="ANC_elbow_special" pos="-0.0235154 -0.00847846 0" class="path"/>
          <site name="PT_elbow_special" pos="-0.00270906 0.0154097 0" class="path"/>
          <site name="ECRL_elbow_special" pos="-0.0116336 -0.0275962 0" class="path"/>
          <site name="EDCL_elbow_special" pos="-0.00605698 -0.0312886 0" class="path"/>
          <site name="EDCR_elbow_special" pos="-0.00743581 -0.0302935 0" class="path"/>
          <site name="EDCM_elbow_special" pos="-0.00546419 -0.0319001 0" class="path"/>
          <site name="EDCI_elbow_special" pos="-0.00514802 -0.0313014 0" class="path"/>
          <site name="ECU_elbow_special" pos="-0.00522919 -0.031149 0" class="path"/>
          <site name="FCU_elbow_special" pos="-0.00294889 0.023167 0" class="path"/>
          <site name="FCR_elbow_special" pos="0.00204131 0.0203109 0" class="path"/>
          <site name="FDSL_elbow_special" pos="0.000497881 0.0225699 0" class="path"/>
          <site name="FDSR_elbow_special" pos="0.000636166 0.0216611 0" class="path"/>
        </body>
        <body name="forearm" pos="0.00611 0.0123 -0.2904">
          <inertial pos="0.004365 -0.03143 -0.12576" mass="1.3389" diaginertia="0.00827148 0.00827148 0.000827148"/>
          <joint name="elbow" range="0 2.61799387799"/>
          <geom name="forearm_bone" class="bone" fromto="0 0 0 0.00873 -0.06286 -0.25152"/>
          <site name="elbow_centre" class="joint_site"/>
          <site name="forearm_com" pos="0.004365 -0.03143 -0.12576"/>
          <site name="BIClong_insertion" pos="0.0075 -0.02179 -0.04839" class="path"/>
          <site name="BICshort_insertion" pos="0.0075 -0.02179 -0.04839" class="path"/>
          <site name="BRA_insertion" pos="-0.00321 -0.0009 -0.0239" class="path"/>
          <site name="BRD_insertion" pos="0.00842 -0.08446 -0.22802" class="path"/>
          <site name="TRIlong_insertion" pos="-0.02191 0.00078 0.01046" class="path"/>
          <site name="TRIlat_insertion" pos="-0.02191 0.00078 0.01046" class="path"/>
          <site name="TRImed_insertion" pos="-0.02191 0.00078 0.01046" class="path"/>
          <site name="ANC_insertion" pos="-0.02533 -0.006 -0.00124" class="path"/>
          <site name="PT_insertion" pos="-0.00434 -0.05661 -0.1188" class="path"/>
          <site name="FPL_origin" pos="-0.0042 -0.03952 -0.10611" class="path"/>
          <site name="FDSM_origin" pos="-0.0067 0.00191 -0.02713" class="path"/>
          <site name="FDSI_origin" pos="-0.00677 0.00137 -0.02819" class="path"/>
          <body name="wrist_bisector" pos="0.00873 -0.06286 -0.25152">
            <inertial pos="0 0 0" mass="1e-06" diaginertia="1e-10 1e-10 1e-10"/>
            <joint name="wrist_bisector" class="bisector" range="-0.610865238198 0.698131700798"/>
            <site name="ECRL_wrist_special" pos="-0.00521827 -0.0175658 0" class="path"/>
            <site name="ECRB_wrist_special" pos="-0.00657741 -0.00745242 0" class="path"/>
            <site name="EDCL_wrist_special" pos="0.0397315 -0.00316449 0" class="path"/>
            <site name="EDCR_wrist_special" pos="0.0404718 -0.00940338 0" class="path"/>
            <site name="EDCM_wrist_special" pos="0.0468056 -0.0185127 0" class="path"/>
            <site name="EDCI_wrist_special" pos="0.0413824 -0.02359 0" class="path"/>
            <site name="ECU_wrist_special" pos="0.00107603 0.0172179 0" class="path"/>
            <site name="FCU_wrist_special" pos="0.00710992 0.0215419 0" class="path"/>
            <site name="FCR_wrist_special" pos="0.00495599 -0.00730985 0" class="path"/>
            <site name="FPL_wrist_special" pos="0.0281422 -0.0224021 0" class="path"/>
            <site name="FDSL_wrist_special" pos="0.0335928 0.01967 0" class="path"/>
            <site name="FDSR_wrist_special" pos="0.0343212 0.0119085 0" class="path"/>
            <site name="FDSM_wrist_special" pos="0.0300187 -0.0018418 0" class="path"/>
            <site name="FDSI_wrist_special" pos="0.0238788 -0.00957349 0" class="path"/>
          </body>
          <body name="hand" pos="0.00873 -0.06286 -0.25152">
            <inertial pos="-0.0002 -0.00651 -0.04023" mass="0.582" diaginertia="0.000341061 0.000341061 3.41061e-05"/>
            <joint name="wrist" range="-1.2217304764 1.3962634016"/>
            <geom name="hand_bone" class="bone" fromto="0 0 0 -0.0004 -0.01302 -0.08046"/>
            <site name="wrist_centre" class="joint_site"/>
            <site name="hand_com" pos="-0.0002 -0.00651 -0.04023"/>
            <site name="hand_end" pos="-0.0004 -0.01302 -0.08046" size="0.005" rgba="0 0 0 1"/>
            <site name="ECRL_insertion" pos="-0.00313 -0.02485 -0.03468" class="path"/>
            <site name="ECRB_insertion" pos="-0.00713 -0.01179 -0.02658" class="path"/>
            <site name="EDCL_insertion" pos="0.05746 -0.01446 -0.08179" class="path"/>
            <site name="EDCR_insertion" pos="0.05936 -0.0234 -0.08388" class="path"/>
            <site name="EDCM_insertion" pos="0.06637 -0.03438 -0.08067" class="path"/>
            <site name="EDCI_insertion" pos="0.06002 -0.04219 -0.08483" class="path"/>
            <site name="ECU_insertion" pos="0.00291 0.01545 -0.03068" class="path"/>
            <site name="FCU_insertion" pos="0.00959 0.01303 -0.0332" class="path"/>
            <site name="FCR_insertion" pos="0.0064 -0.01853 -0.03119" class="path"/>
            <site name="FPL_insertion" pos="0.05101 -0.04787 -0.08096" class="path"/>
            <site name="FDSL_insertion" pos="0.04728 -0.00185 -0.08231" class="path"/>
            <site name="FDSR_insertion" pos="0.04935 -0.01382 -0.08912" class="path"/>
            <site name="FDSM_insertion" pos="0.04876 -0.02931 -0.09253" class="path"/>
            <site name="FDSI_insertion" pos="0.0403 -0.04035 -0.09313" class="path"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <joint name="shoulder_bisector" joint1="shoulder_bisector" joint2="shoulder" polycoef="0 0.5 0 0 0"/>
    <joint name="elbow_bisector" joint1="elbow_bisector" joint2="elbow" polycoef="0 0.5 0 0 0"/>
    <joint name="wrist_bisector" joint1="wrist_bisector" joint2="wrist" polycoef="0 0.5 0 0 0"/>
  </equality>
  <tendon>
    <spatial name="BIClong" class="muscle">
      <site site="BIClong_origin"/>
      <site site="BIClong_shoulder_special"/>
      <site site="BIClong_elbow_special"/>
      <site site="BIClong_insertion"/>
    </spatial>
    <spatial name="BICshort" class="muscle">  <!-- shoulder: origin-insertion line does not cross the joint plane -->
      <site site="BICshort_origin"/>
      <site site="BICshort_elbow_special"/>
      <site site="BICshort_insertion"/>
    </spatial>
    <spatial name="BRA" class="muscle">
      <site site="BRA_origin"/>
      <site site="BRA_elbow_special"/>
      <site site="BRA_insertion"/>
    </spatial>
    <spatial name="BRD" class="muscle">
      <site site="BRD_origin"/>
      <site site="BRD_elbow_special"/>
      <site site="BRD_insertion"/>
    </spatial>
    <spatial name="TRIlong" class="muscle">  <!-- shoulder: origin-insertion line does not cross the joint plane; elbow: origin-insertion line does not cross the joint plane -->
      <site site="TRIlong_origin"/>
      <site site="TRIlong_insertion"/>
    </spatial>
    <spatial name="TRIlat" class="muscle">  <!-- elbow: origin-insertion line does not cross the joint plane -->
      <site site="TRIlat_origin"/>
      <site site="TRIlat_insertion"/>
    </spatial>
    <spatial name="TRImed" class="muscle">  <!-- elbow: origin-insertion line does not cross the joint plane -->
      <site site="TRImed_origin"/>
      <site site="TRImed_insertion"/>
    </spatial>
    <spatial name="ANC" class="muscle">
      <site site="ANC_origin"/>
      <site site="ANC_elbow_special"/>
      <site site="ANC_insertion"/>
    </spatial>
    <spatial name="PT" class="muscle">
      <site site="PT_origin"/>
      <site site="PT_elbow_special"/>
      <site site="PT_insertion"/>
    </spatial>
    <spatial name="ECRL" class="muscle">
      <site site="ECRL_origin"/>
      <site site="ECRL_elbow_special"/>
      <site site="ECRL_wrist_special"/>
      <site site="ECRL_insertion"/>
    </spatial>
    <spatial name="ECRB" class="muscle">  <!-- elbow: origin-insertion line does not cross the joint plane -->
      <site site="ECRB_origin"/>
      <site site="ECRB_wrist_special"/>
      <site site="ECRB_insertion"/>
    </spatial>
    <spatial name="EDCL" class="muscle">
      <site site="EDCL_origin"/>
      <site site="EDCL_elbow_special"/>
      <site site="EDCL_wrist_special"/>
      <site site="EDCL_insertion"/>
    </spatial>
    <spatial name="EDCR" class="muscle">
      <site site="EDCR_origin"/>
      <site site="EDCR_elbow_special"/>
      <site site="EDCR_wrist_special"/>
      <site site="EDCR_insertion"/>
    </spatial>
    <spatial name="EDCM" class="muscle">
      <site site="EDCM_origin"/>
      <site site="EDCM_elbow_special"/>
      <site site="EDCM_wrist_special"/>
      <site site="EDCM_insertion"/>
    </spatial>
    <spatial name="EDCI" class="muscle">
      <site site="EDCI_origin"/>
      <site site="EDCI_elbow_special"/>
      <site site="EDCI_wrist_special"/>
      <site site="EDCI_insertion"/>
    </spatial>
    <spatial name="ECU" class="muscle">
      <site site="ECU_origin"/>
      <site site="ECU_elbow_special"/>
      <site site="ECU_wrist_special"/>
      <site site="ECU_insertion"/>
    </spatial>
    <spatial name="FCU" class="muscle">
      <site site="FCU_origin"/>
      <site site="FCU_elbow_special"/>
      <site site="FCU_wrist_special"/>
      <site site="FCU_insertion"/>
    </spatial>
    <spatial name="FCR" class="muscle">
      <site site="FCR_origin"/>
      <site site="FCR_elbow_special"/>
      <site site="FCR_wrist_special"/>
      <site site="FCR_insertion"/>
    </spatial>
    <spatial name="FPL" class="muscle">
      <site site="FPL_origin"/>
      <site site="FPL_wrist_special"/>
      <site site="FPL_insertion"/>
    </spatial>
    <spatial name="FDSL" class="muscle">
      <site site="FDSL_origin"/>
      <site site="FDSL_elbow_special"/>
      <site site="FDSL_wrist_special"/>
      <site site="FDSL_insertion"/>
    </spatial>
    <spatial name="FDSR" class="muscle">
      <site site="FDSR_origin"/>
      <site site="FDSR_elbow_special"/>
      <site site="FDSR_wrist_special"/>
      <site site="FDSR_insertion"/>
    </spatial>
    <spatial name="FDSM" class="muscle">
      <site site="FDSM_origin"/>
      <site site="FDSM_wrist_special"/>
      <site site="FDSM_insertion"/>
    </spatial>
    <spatial name="FDSI" class="muscle">
      <site site="FDSI_origin"/>
      <site site="FDSI_wrist_special"/>
      <site site="FDSI_insertion"/>
    </spatial>
  </tendon>
  <actuator>
    <muscle name="BIClong" tendon="BIClong" force="525.1" lengthrange="0.330408 0.398996"/>
    <muscle name="BICshort" tendon="BICshort" force="316.8" lengthrange="0.302921 0.358211"/>
    <muscle name="BRA" tendon="BRA" force="1177.37" lengthrange="0.140671 0.145659"/>
    <muscle name="BRD" tendon="BRD" force="276" lengthrange="0.327275 0.344488"/>
    <muscle name="TRIlong" tendon="TRIlong" force="771.8" lengthrange="0.245529 0.351537"/>
    <muscle name="TRIlat" tendon="TRIlat" force="717.5" lengthrange="0.154770 0.189373"/>
    <muscle name="TRImed" tendon="TRImed" force="717.5" lengthrange="0.143239 0.178403"/>
    <muscle name="ANC" tendon="ANC" force="283.2" lengthrange="0.021505 0.064183"/>
    <muscle name="PT" tendon="PT" force="557.2" lengthrange="0.155893 0.160543"/>
    <muscle name="ECRL" tendon="ECRL" force="337.3" lengthrange="0.317318 0.352648"/>
    <muscle name="ECRB" tendon="ECRB" force="252.5" lengthrange="0.267149 0.290148"/>
    <muscle name="EDCL" tendon="EDCL" force="39.4" lengthrange="0.298642 0.402992"/>
    <muscle name="EDCR" tendon="EDCR" force="109.2" lengthrange="0.301200 0.409541"/>
    <muscle name="EDCM" tendon="EDCM" force="94.4" lengthrange="0.294104 0.411402"/>
    <muscle name="EDCI" tendon="EDCI" force="48.8" lengthrange="0.304881 0.409786"/>
    <muscle name="ECU" tendon="ECU" force="192.9" lengthrange="0.282647 0.296330"/>
    <muscle name="FCU" tendon="FCU" force="479.8" lengthrange="0.299414 0.321732"/>
    <muscle name="FCR" tendon="FCR" force="407.9" lengthrange="0.304325 0.319227"/>
    <muscle name="FPL" tendon="FPL" force="201" lengthrange="0.213566 0.275921"/>
    <muscle name="FDSL" tendon="FDSL" force="75.3" lengthrange="0.323648 0.401735"/>
    <muscle name="FDSR" tendon="FDSR" force="171.2" lengthrange="0.329621 0.409120"/>
    <muscle name="FDSM" tendon="FDSM" force="258.8" lengthrange="0.301388 0.369484"/>
    <muscle name="FDSI" tendon="FDSI" force="162.5" lengthrange="0.309755 0.363804"/>
  </actuator>
</mujoco>
