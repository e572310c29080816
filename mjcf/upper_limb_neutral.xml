<!--
  limbsim: three-segment right upper limb (arm, forearm, hand), anatomical routing (neutral forearm): reference via points, elbow wrapping surfaces, two-hinge wrist (radiocarpal and midcarpal).
  Written by limbsim/models/paper_arm/mjcf_writer.py (python -m limbsim.models.paper_arm.mjcf_writer); do not edit by hand.
  Frames and signs (SI units, radians):
    world: origin at the H-point (mid-point of the hip joint centres); X ventral, Y mediolateral
      (to the body's left: this is a right arm, so +Y points medially), Z cranial.
    shoulder_frame: the fixed frame (thorax and scapula) at the right glenohumeral centre,
      (-0.034, -0.17, 0.525) m from the H-point (standing; mean of the Rajagopal 2016 and Hamner 2010
      OpenSim full-body models).
    arm, forearm, hand: origin at the proximal joint centre, axes parallel to the world in the
      initial posture (arm hanging, forearm neutral: palm to the body).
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
<mujoco model="limbsim_upper_limb_anatomical">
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
    <numeric name="reference_com_hand" data="-0.00299 0.00113 -0.04245"/>
    <numeric name="tendon_slack_length_BIClong" data="0.270654"/>
    <numeric name="tendon_slack_length_BICshort" data="0.192305"/>
    <numeric name="tendon_slack_length_BRA" data="0.053285"/>
    <numeric name="tendon_slack_length_BRD" data="0.133115"/>
    <numeric name="tendon_slack_length_TRIlong" data="0.142999"/>
    <numeric name="tendon_slack_length_TRIlat" data="0.098000"/>
    <numeric name="tendon_slack_length_TRImed" data="0.090798"/>
    <numeric name="tendon_slack_length_ANC" data="0.018005"/>
    <numeric name="tendon_slack_length_PT" data="0.098061"/>
    <numeric name="tendon_slack_length_ECRL" data="0.242475"/>
    <numeric name="tendon_slack_length_ECRB" data="0.222243"/>
    <numeric name="tendon_slack_length_EDCL" data="0.321392"/>
    <numeric name="tendon_slack_length_EDCR" data="0.352854"/>
    <numeric name="tendon_slack_length_EDCM" data="0.268971"/>
    <numeric name="tendon_slack_length_EDCI" data="0.353995"/>
    <numeric name="tendon_slack_length_ECU" data="0.228465"/>
    <numeric name="tendon_slack_length_FCU" data="0.265237"/>
    <numeric name="tendon_slack_length_FCR" data="0.244171"/>
    <numeric name="tendon_slack_length_FPL" data="0.196995"/>
    <numeric name="tendon_slack_length_FDSL" data="0.335851"/>
    <numeric name="tendon_slack_length_FDSR" data="0.325775"/>
    <numeric name="tendon_slack_length_FDSM" data="0.293373"/>
    <numeric name="tendon_slack_length_FDSI" data="0.273647"/>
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
      <site name="BIClong_p0" pos="-0.02168 0.02205 0.01047" class="path"/>
      <site name="BIClong_p1" pos="-0.01139 0.01361 0.02091" class="path"/>
      <site name="BICshort_p0" pos="0.02223 0.03525 -0.00531" class="path"/>
      <site name="BICshort_p1" pos="0.01048 0.02493 -0.03304" class="path"/>
      <site name="TRIlong_p0" pos="-0.0361 0.02277 -0.00673" class="path"/>
      <body name="arm">
        <inertial pos="0.00305 0.00615 -0.1452" mass="1.9976" diaginertia="0.0175058 0.0175058 0.00175058"/>
        <joint name="shoulder" range="-1.0471975512 3.14159265359"/>
        <geom name="arm_bone" class="bone" fromto="0 0 0 0.0061 0.0123 -0.2904"/>
        <site name="arm_com" pos="0.00305 0.00615 -0.1452"/>
          <geom name="Elbow_BIC_BRD_wrap" class="wrap" type="cylinder" size="0.015 0.05" pos="0.0019 0.014 -0.289" quat="0.750698 0.654304 0.0913122 0"/>
          <site name="Elbow_BIC_BRD_side" pos="0.0269 0.014 -0.289" class="side"/>
          <geom name="TRI_wrap" class="wrap" type="cylinder" size="0.016 0.05" pos="0.0028 0.0119 -0.2919" quat="0.754883 0.655846 -0.00417272 0"/>
          <site name="TRI_side" pos="-0.0232 0.0119 -0.2919" class="side"/>
          <geom name="ANC_wrap" class="wrap" type="sphere" size="0.02" pos="0.0134 0.0008 -0.2861"/>
          <site name="ANC_side" pos="-0.0166 0.0008 -0.2861" class="side"/>
          <geom name="BRA_wrap" class="wrap" type="cylinder" size="0.0155 0.05" pos="0.0019 0.014 -0.289" quat="0.750698 0.654304 0.0913122 0"/>
          <site name="BRA_side" pos="0.0274 0.014 -0.289" class="side"/>
          <geom name="Elbow_PT_ECRL_PT_wrap" class="wrap" type="sphere" size="0.0128571" pos="0.005449 0.0286221 -0.29073"/>
          <site name="Elbow_PT_ECRL_PT_side" pos="0.0283061 0.0286221 -0.29073" class="side"/>
          <geom name="Elbow_PT_ECRL_FCU_wrap" class="wrap" type="cylinder" size="0.00665999 0.05" pos="0.003 0.0069 -0.2872" quat="0.76138 0.644224 -0.0726312 0"/>
          <site name="Elbow_PT_ECRL_FCU_side" pos="0.01966 0.0069 -0.2872" class="side"/>
          <geom name="Elbow_PT_ECRL_FCR_wrap" class="wrap" type="sphere" size="0.0128571" pos="0.005449 0.0286221 -0.29073"/>
          <site name="Elbow_PT_ECRL_FCR_side" pos="0.0283061 0.0286221 -0.29073" class="side"/>
          <geom name="Elbow_PT_ECRL_FDSL_wrap" class="wrap" type="sphere" size="0.0128571" pos="0.005449 0.0286221 -0.29073"/>
          <site name="Elbow_PT_ECRL_FDSL_side" pos="0.0283061 0.0286221 -0.29073" class="side"/>
          <geom name="Elbow_PT_ECRL_FDSR_wrap" class="wrap" type="sphere" size="0.0128571" pos="0.005449 0.0286221 -0.29073"/>
          <site name="Elbow_PT_ECRL_FDSR_side" pos="0.0283061 0.0286221 -0.29073" class="side"/>
          <geom name="Elbow_PT_ECRL_ECRL_wrap" class="wrap" type="cylinder" size="0.0115 0.05" pos="0.003 0.0069 -0.2872" quat="0.76138 0.644224 -0.0726312 0"/>
          <site name="Elbow_PT_ECRL_ECRL_side" pos="0.0245 0.0069 -0.2872" class="side"/>
        <site name="BIClong_p2" pos="0.02131 -0.01028 0.01793" class="path"/>
        <site name="BIClong_p3" pos="0.02378 -0.01201 -0.00511" class="path"/>
        <site name="BIClong_p4" pos="0.01345 -0.00136 -0.02827" class="path"/>
        <site name="BIClong_p5" pos="0.01068 0.00165 -0.07736" class="path"/>
        <site name="BIClong_p6" pos="0.01703 -0.00024 -0.12125" class="path"/>
        <site name="BIClong_p7" pos="0.0228 0.0063 -0.1754" class="path"/>
        <site name="BICshort_p2" pos="0.01117 0.01101 -0.07576" class="path"/>
        <site name="BICshort_p3" pos="0.01703 0.01079 -0.12125" class="path"/>
        <site name="BICshort_p4" pos="0.0228 0.0063 -0.1754" class="path"/>
        <site name="BRA_p0" pos="0.0068 0.0036 -0.1739" class="path"/>
        <site name="BRD_p0" pos="-0.0098 -0.00223 -0.19963" class="path"/>
        <site name="TRIlong_p1" pos="-0.02714 0.00664 -0.11441" class="path"/>
        <site name="TRIlong_p2" pos="-0.03184 0.01217 -0.22637" class="path"/>
        <site name="TRIlong_p3" pos="-0.01743 0.01208 -0.26757" class="path"/>
        <site name="TRIlat_p0" pos="-0.00599 -0.00428 -0.12646" class="path"/>
        <site name="TRIlat_p1" pos="-0.02344 -0.00928 -0.14528" class="path"/>
        <site name="TRIlat_p2" pos="-0.03184 0.01217 -0.22637" class="path"/>
        <site name="TRIlat_p3" pos="-0.01743 0.01208 -0.26757" class="path"/>
        <site name="TRImed_p0" pos="-0.00838 0.00906 -0.13695" class="path"/>
        <site name="TRImed_p1" pos="-0.02601 0.0108 -0.15139" class="path"/>
        <site name="TRImed_p2" pos="-0.03184 0.01217 -0.22637" class="path"/>
        <site name="TRImed_p3" pos="-0.01743 0.01208 -0.26757" class="path"/>
        <site name="ANC_p0" pos="-0.00744 -0.00979 -0.28359" class="path"/>
        <site name="PT_p0" pos="0.0036 0.0365 -0.2759" class="path"/>
        <site name="ECRL_p0" pos="-0.0073 -0.0091 -0.2609" class="path"/>
        <site name="ECRB_p0" pos="0.01349 -0.01698 -0.29048" class="path"/>
        <site name="EDCL_p0" pos="-0.0004 -0.0187 -0.28831" class="path"/>
        <site name="EDCR_p0" pos="-0.00156 -0.01782 -0.28936" class="path"/>
        <site name="EDCM_p0" pos="0.00051 -0.01949 -0.28984" class="path"/>
        <site name="EDCI_p0" pos="0.00065 -0.01869 -0.28898" class="path"/>
        <site name="ECU_p0" pos="0.00083 -0.0188 -0.28955" class="path"/>
        <site name="FCU_p0" pos="0.00219 0.0388 -0.2774" class="path"/>
        <site name="FCR_p0" pos="0.00758 0.03705 -0.27806" class="path"/>
        <site name="FDSL_p0" pos="0.00421 0.03864 -0.27598" class="path"/>
        <site name="FDSR_p0" pos="0.00479 0.03731 -0.2788" class="path"/>
        <body name="forearm" pos="0.0061 0.0123 -0.2904">
          <inertial pos="0.0092 -0.0225 -0.12675" mass="1.3389" diaginertia="0.00818985 0.00818985 0.000818985"/>
          <joint name="elbow" axis="0.0494 -0.998108 0.0366" range="0 2.61799387799"/>
          <geom name="forearm_bone" class="bone" fromto="0 0 0 0.0184 -0.045 -0.2535"/>
          <site name="elbow_centre" class="joint_site"/>
          <site name="forearm_com" pos="0.0092 -0.0225 -0.12675"/>
          <site name="BIClong_p8" pos="0.00312 -0.00643 -0.0465" class="path"/>
          <site name="BIClong_p9" pos="-0.0016 -0.018 -0.049" class="path"/>
          <site name="BICshort_p5" pos="0.00312 -0.00643 -0.0465" class="path"/>
          <site name="BICshort_p6" pos="-0.0016 -0.018 -0.049" class="path"/>
          <site name="BRA_p3" pos="-0.0032 -0.0009 -0.0239" class="path"/>
          <site name="BRD_p1" pos="0.03617 -0.04315 -0.13892" class="path"/>
          <site name="BRD_p2" pos="0.0423 -0.0424 -0.2325" class="path"/>
          <site name="TRIlong_p4" pos="-0.0219 0.00078 0.01046" class="path"/>
          <site name="TRIlat_p4" pos="-0.0219 0.00078 0.01046" class="path"/>
          <site name="TRImed_p4" pos="-0.0219 0.00078 0.01046" class="path"/>
          <site name="ANC_p1" pos="-0.02532 -0.006 -0.00124" class="path"/>
          <site name="PT_p1" pos="0.00846 0.01432 -0.03373" class="path"/>
          <site name="PT_p2" pos="0.01219 0.00219 -0.06516" class="path"/>
          <site name="PT_p3" pos="0.024 -0.0294 -0.1049" class="path"/>
          <site name="PT_p4" pos="0.0258 -0.0398 -0.1203" class="path"/>
          <site name="ECRL_p1" pos="0.03235 -0.04779 -0.14613" class="path"/>
          <site name="ECRL_p2" pos="0.04283 -0.0562 -0.24834" class="path"/>
          <site name="ECRB_p1" pos="0.02945 -0.04385 -0.14236" class="path"/>
          <site name="ECRB_p2" pos="0.03589 -0.05937 -0.23955" class="path"/>
          <site name="EDCL_p1" pos="0.0017 -0.03405 -0.05038" class="path"/>
          <site name="EDCL_p2" pos="0.01033 -0.05618 -0.23454" class="path"/>
          <site name="EDCR_p1" pos="0.003 -0.03552 -0.05141" class="path"/>
          <site name="EDCR_p2" pos="0.00922 -0.06284 -0.23516" class="path"/>
          <site name="EDCM_p1" pos="0.00356 -0.03528 -0.05098" class="path"/>
          <site name="EDCM_p2" pos="0.0148 -0.06223 -0.23473" class="path"/>
          <site name="EDCI_p1" pos="0.00268 -0.03483 -0.05068" class="path"/>
          <site name="EDCI_p2" pos="0.01573 -0.06196 -0.23464" class="path"/>
          <site name="ECU_p1" pos="-0.01391 -0.02947 -0.03201" class="path"/>
          <site name="ECU_p2" pos="-0.01705 -0.02868 -0.05428" class="path"/>
          <site name="ECU_p3" pos="-0.01793 -0.03278 -0.09573" class="path"/>
          <site name="ECU_p4" pos="-0.01381 -0.05481 -0.23846" class="path"/>
          <site name="ECU_ECU_ring1" pos="-0.01373 -0.05437 -0.24942" class="path"/>
          <site name="ECU_ECU_ring2" pos="-0.01311 -0.05394 -0.25238" class="path"/>
          <site name="FCU_p1" pos="0.00989 -0.0205 -0.1956" class="path"/>
          <site name="FCU_p2" pos="0.01122 -0.02969 -0.23477" class="path"/>
          <site name="FCR_p1" pos="0.0215 -0.02127 -0.23093" class="path"/>
          <site name="FPL_p0" pos="0.01011 -0.03769 -0.10608" class="path"/>
          <site name="FPL_p1" pos="0.01698 -0.03915 -0.14675" class="path"/>
          <site name="FPL_p2" pos="0.01909 -0.03988 -0.19082" class="path"/>
          <site name="FPL_p3" pos="0.0384 -0.0358 -0.24321" class="path"/>
          <site name="FDSL_p1" pos="0.01417 -0.02205 -0.19868" class="path"/>
          <site name="FDSR_p1" pos="0.01611 -0.02267 -0.19816" class="path"/>
          <site name="FDSM_p0" pos="-0.00669 0.00191 -0.02713" class="path"/>
          <site name="FDSM_p1" pos="0.01939 -0.02424 -0.19856" class="path"/>
          <site name="FDSI_p0" pos="-0.00676 0.00137 -0.02819" class="path"/>
          <site name="FDSI_p1" pos="0.02185 -0.02552 -0.19773" class="path"/>
          <body name="proximal_row" pos="0.0184 -0.045 -0.2535">
            <inertial pos="0 0 0" mass="1e-06" diaginertia="1e-10 1e-10 1e-10"/>
            <joint name="wrist_bisector" class="bisector" range="-0.610865238198 0.698131700798"/>
            <site name="wrist_centre" class="joint_site"/>
            <geom name="FPL_carpal_wrap" class="wrap" type="cylinder" size="0.01 0.03" pos="0.017 0.0033 -0.025" quat="0.688676 0.0665901 0.722005 0"/>
            <site name="FPL_carpal_side" pos="0.0182317 0.018043 -0.0274751" class="side"/>
            <geom name="FDS_carpal_wrap" class="wrap" type="cylinder" size="0.0125 0.03" pos="0.0012 0.0003 -0.0057" quat="0.70079 0.0581008 0.710997 0"/>
            <site name="FDS_carpal_side" pos="0.00262784 0.017741 -0.00555387" class="side"/>
            <site name="ECRL_ECRL_ring1" pos="0.02336 -0.01278 -0.00879" class="path"/>
            <site name="ECRL_ECRL_ring2" pos="0.02316 -0.01269 -0.01135" class="path"/>
            <site name="ECRB_ECRB_ring1" pos="0.01251 -0.01688 -0.0113" class="path"/>
            <site name="ECRB_ECRB_ring2" pos="0.01162 -0.01615 -0.01541" class="path"/>
            <site name="EDCL_EDCL_ring1" pos="-0.01315 -0.01424 -0.00301" class="path"/>
            <site name="EDCL_EDCL_ring2" pos="-0.01364 -0.01417 -0.00568" class="path"/>
            <site name="EDCR_EDCR_ring1" pos="-0.01017 -0.01701 -0.00941" class="path"/>
            <site name="EDCR_EDCR_ring2" pos="-0.01019 -0.01697 -0.01002" class="path"/>
            <site name="EDCM_EDCM_ring" pos="-0.0007 -0.0191 -0.0117" class="path"/>
            <site name="EDCI_EDCI_ring1" pos="0.00678 -0.01875 -0.01239" class="path"/>
            <site name="EDCI_EDCI_ring2" pos="0.00695 -0.01877 -0.01301" class="path"/>
            <site name="FCU_FCU_ring1" pos="-0.01169 0.01583 -0.01238" class="path"/>
            <site name="FCU_FCU_ring2" pos="-0.01237 0.01489 -0.016" class="path"/>
            <site name="FCR_FCR_ring1" pos="0.00444 0.01813 -0.0044" class="path"/>
            <site name="FCR_FCR_ring2" pos="0.00452 0.01799 -0.00479" class="path"/>
            <site name="FPL_p4" pos="0.02268 0.01314 -0.00623" class="path"/>
            <body name="hand" pos="0.00399 -0.00233 -0.01505">
              <inertial pos="-0.001645 -0.003435 -0.025225" mass="0.582" diaginertia="0.000341048 0.000341048 3.41048e-05"/>
              <joint name="wrist" range="-1.2217304764 1.3962634016"/>
              <joint name="wrist_midcarpal" class="bisector" range="-0.698131700798 0.610865238198"/>
              <site name="midcarpal_centre" class="joint_site"/>
              <geom name="hand_bone" class="bone" fromto="-0.00399 0.00233 0.01505 0.0007 -0.0092 -0.0655"/>
              <site name="hand_com" pos="-0.001645 -0.003435 -0.025225"/>
              <site name="hand_end" pos="0.0007 -0.0092 -0.0655" size="0.005" rgba="0 0 0 1"/>
              <site name="ECRL_p3" pos="0.01717 -0.00583 -0.02122" class="path"/>
              <site name="ECRB_p3" pos="0.005 -0.0085 -0.01136" class="path"/>
              <site name="EDCL_p3" pos="-0.02464 -0.00169 -0.04402" class="path"/>
              <site name="EDCL_p4" pos="-0.02381 -0.00077 -0.04734" class="path"/>
              <site name="EDCL_p5" pos="-0.02395 0.01001 -0.06613" class="path"/>
              <site name="EDCL_p6" pos="-0.01798 0.02711 -0.07847" class="path"/>
              <site name="EDCL_p7" pos="-0.01178 0.03779 -0.07877" class="path"/>
              <site name="EDCL_p8" pos="-0.0015 0.04586 -0.07586" class="path"/>
              <site name="EDCL_p9" pos="0.00201 0.04794 -0.07487" class="path"/>
              <site name="EDCR_p3" pos="-0.01564 -0.00934 -0.0555" class="path"/>
              <site name="EDCR_p4" pos="-0.01427 -0.01161 -0.05819" class="path"/>
              <site name="EDCR_p5" pos="-0.0158 0.00421 -0.07216" class="path"/>
              <site name="EDCR_p6" pos="-0.00825 0.0226 -0.08735" class="path"/>
              <site name="EDCR_p7" pos="-0.00272 0.03409 -0.08806" class="path"/>
              <site name="EDCR_p8" pos="0.00763 0.04658 -0.08026" class="path"/>
              <site name="EDCR_p9" pos="0.01069 0.04941 -0.07809" class="path"/>
              <site name="EDCM_p3" pos="0.00039 -0.01491 -0.05274" class="path"/>
              <site name="EDCM_p4" pos="-0.00087 -0.01452 -0.05574" class="path"/>
              <site name="EDCM_p5" pos="0.00186 -0.00597 -0.07718" class="path"/>
              <site name="EDCM_p6" pos="0.01007 0.01774 -0.09313" class="path"/>
              <site name="EDCM_p7" pos="0.01321 0.03056 -0.09558" class="path"/>
              <site name="EDCM_p8" pos="0.01857 0.04759 -0.08525" class="path"/>
              <site name="EDCM_p9" pos="0.02056 0.05341 -0.07993" class="path"/>
              <site name="EDCM_p10" pos="0.02195 0.05663 -0.07701" class="path"/>
              <site name="EDCI_p3" pos="0.01543 -0.01639 -0.0468" class="path"/>
              <site name="EDCI_p4" pos="0.01897 -0.01438 -0.05654" class="path"/>
              <site name="EDCI_p5" pos="0.01994 -0.00594 -0.07678" class="path"/>
              <site name="EDCI_p6" pos="0.02945 0.01245 -0.09162" class="path"/>
              <site name="EDCI_p7" pos="0.03121 0.02905 -0.09349" class="path"/>
              <site name="EDCI_p8" pos="0.03013 0.04268 -0.08487" class="path"/>
              <site name="EDCI_p9" pos="0.02929 0.04966 -0.08103" class="path"/>
              <site name="ECU_p5" pos="-0.02251 0.00128 -0.01401" class="path"/>
              <site name="FCU_p3" pos="-0.02036 0.00752 -0.01765" class="path"/>
              <site name="FCR_p2" pos="0.01124 0.00418 -0.01844" class="path"/>
              <site name="FPL_p5" pos="0.01244 0.02089 -0.02207" class="path"/>
              <site name="FPL_p6" pos="0.01641 0.02221 -0.02621" class="path"/>
              <site name="FPL_p7" pos="0.02457 0.02237 -0.03294" class="path"/>
              <site name="FPL_p8" pos="0.02827 0.03055 -0.05482" class="path"/>
              <site name="FPL_p9" pos="0.03511 0.03749 -0.06519" class="path"/>
              <site name="FPL_p10" pos="0.03533 0.04118 -0.07656" class="path"/>
              <site name="FDSL_p2" pos="-0.00235 0.01376 -0.01393" class="path"/>
              <site name="FDSL_p3" pos="-0.01995 0.00742 -0.04281" class="path"/>
              <site name="FDSL_p4" pos="-0.02044 0.01878 -0.05981" class="path"/>
              <site name="FDSL_p5" pos="-0.01713 0.02753 -0.07245" class="path"/>
              <site name="FDSL_p6" pos="-0.01156 0.03656 -0.07271" class="path"/>
              <site name="FDSL_p7" pos="-0.01059 0.03796 -0.07271" class="path"/>
              <site name="FDSR_p2" pos="-0.00082 0.01359 -0.01344" class="path"/>
              <site name="FDSR_p3" pos="-0.00977 -4e-05 -0.05179" class="path"/>
              <site name="FDSR_p4" pos="-0.01323 0.0102 -0.0667" class="path"/>
              <site name="FDSR_p5" pos="-0.00788 0.02503 -0.08027" class="path"/>
              <site name="FDSR_p6" pos="-0.00299 0.03395 -0.08125" class="path"/>
              <site name="FDSR_p7" pos="0.00062 0.03892 -0.08092" class="path"/>
              <site name="FDSM_p2" pos="0.0068 0.01399 -0.01377" class="path"/>
              <site name="FDSM_p3" pos="0.00471 0.00132 -0.03332" class="path"/>
              <site name="FDSM_p4" pos="0.00542 -0.0006 -0.0566" class="path"/>
              <site name="FDSM_p5" pos="0.00555 0.00338 -0.07224" class="path"/>
              <site name="FDSM_p6" pos="0.01167 0.0167 -0.0881" class="path"/>
              <site name="FDSM_p7" pos="0.01301 0.02977 -0.0887" class="path"/>
              <site name="FDSM_p8" pos="0.01568 0.03765 -0.08577" class="path"/>
              <site name="FDSI_p2" pos="0.00889 0.01387 -0.01366" class="path"/>
              <site name="FDSI_p3" pos="0.01061 -0.00024 -0.03787" class="path"/>
              <site name="FDSI_p4" pos="0.01782 -0.00418 -0.05108" class="path"/>
              <site name="FDSI_p5" pos="0.01849 0.00375 -0.07297" class="path"/>
              <site name="FDSI_p6" pos="0.02678 0.01804 -0.08714" class="path"/>
              <site name="FDSI_p7" pos="0.02667 0.02678 -0.0874" class="path"/>
              <site name="FDSI_p8" pos="0.0266 0.02903 -0.08633" class="path"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <joint name="wrist_bisector" joint1="wrist_bisector" joint2="wrist" polycoef="0 0.5 0 0 0" solref="0.004 1"/>
    <joint name="wrist_midcarpal" joint1="wrist_midcarpal" joint2="wrist" polycoef="0 -0.5 0 0 0" solref="0.004 1"/>
  </equality>
  <tendon>
    <spatial name="BIClong" class="muscle">
      <site site="BIClong_p0"/>
      <site site="BIClong_p1"/>
      <site site="BIClong_p2"/>
      <site site="BIClong_p3"/>
      <site site="BIClong_p4"/>
      <site site="BIClong_p5"/>
      <site site="BIClong_p6"/>
      <site site="BIClong_p7"/>
      <geom geom="Elbow_BIC_BRD_wrap" sidesite="Elbow_BIC_BRD_side"/>
      <site site="BIClong_p8"/>
      <site site="BIClong_p9"/>
    </spatial>
    <spatial name="BICshort" class="muscle">
      <site site="BICshort_p0"/>
      <site site="BICshort_p1"/>
      <site site="BICshort_p2"/>
      <site site="BICshort_p3"/>
      <site site="BICshort_p4"/>
      <geom geom="Elbow_BIC_BRD_wrap" sidesite="Elbow_BIC_BRD_side"/>
      <site site="BICshort_p5"/>
      <site site="BICshort_p6"/>
    </spatial>
    <spatial name="BRA" class="muscle">
      <site site="BRA_p0"/>
      <geom geom="BRA_wrap" sidesite="BRA_side"/>
      <site site="BRA_p3"/>
    </spatial>
    <spatial name="BRD" class="muscle">
      <site site="BRD_p0"/>
      <geom geom="Elbow_BIC_BRD_wrap" sidesite="Elbow_BIC_BRD_side"/>
      <site site="BRD_p1"/>
      <site site="BRD_p2"/>
    </spatial>
    <spatial name="TRIlong" class="muscle">
      <site site="TRIlong_p0"/>
      <site site="TRIlong_p1"/>
      <site site="TRIlong_p2"/>
      <site site="TRIlong_p3"/>
      <geom geom="TRI_wrap" sidesite="TRI_side"/>
      <site site="TRIlong_p4"/>
    </spatial>
    <spatial name="TRIlat" class="muscle">
      <site site="TRIlat_p0"/>
      <site site="TRIlat_p1"/>
      <site site="TRIlat_p2"/>
      <site site="TRIlat_p3"/>
      <geom geom="TRI_wrap" sidesite="TRI_side"/>
      <site site="TRIlat_p4"/>
    </spatial>
    <spatial name="TRImed" class="muscle">
      <site site="TRImed_p0"/>
      <site site="TRImed_p1"/>
      <site site="TRImed_p2"/>
      <site site="TRImed_p3"/>
      <geom geom="TRI_wrap" sidesite="TRI_side"/>
      <site site="TRImed_p4"/>
    </spatial>
    <spatial name="ANC" class="muscle">
      <site site="ANC_p0"/>
      <geom geom="ANC_wrap" sidesite="ANC_side"/>
      <site site="ANC_p1"/>
    </spatial>
    <spatial name="PT" class="muscle">
      <site site="PT_p0"/>
      <geom geom="Elbow_PT_ECRL_PT_wrap" sidesite="Elbow_PT_ECRL_PT_side"/>
      <site site="PT_p1"/>
      <site site="PT_p2"/>
      <site site="PT_p3"/>
      <site site="PT_p4"/>
    </spatial>
    <spatial name="ECRL" class="muscle">  <!-- wrist: through the ECRL torus at its tangent points -->
      <site site="ECRL_p0"/>
      <geom geom="Elbow_PT_ECRL_ECRL_wrap" sidesite="Elbow_PT_ECRL_ECRL_side"/>
      <site site="ECRL_p1"/>
      <site site="ECRL_p2"/>
      <site site="ECRL_ECRL_ring1"/>
      <site site="ECRL_ECRL_ring2"/>
      <site site="ECRL_p3"/>
    </spatial>
    <spatial name="ECRB" class="muscle">  <!-- wrist: through the ECRB torus at its tangent points -->
      <site site="ECRB_p0"/>
      <site site="ECRB_p1"/>
      <site site="ECRB_p2"/>
      <site site="ECRB_ECRB_ring1"/>
      <site site="ECRB_ECRB_ring2"/>
      <site site="ECRB_p3"/>
    </spatial>
    <spatial name="EDCL" class="muscle">  <!-- wrist: through the EDCL torus at its tangent points -->
      <site site="EDCL_p0"/>
      <site site="EDCL_p1"/>
      <site site="EDCL_p2"/>
      <site site="EDCL_EDCL_ring1"/>
      <site site="EDCL_EDCL_ring2"/>
      <site site="EDCL_p3"/>
      <site site="EDCL_p4"/>
      <site site="EDCL_p5"/>
      <site site="EDCL_p6"/>
      <site site="EDCL_p7"/>
      <site site="EDCL_p8"/>
      <site site="EDCL_p9"/>
    </spatial>
    <spatial name="EDCR" class="muscle">  <!-- wrist: through the EDCR torus at its tangent points -->
      <site site="EDCR_p0"/>
      <site site="EDCR_p1"/>
      <site site="EDCR_p2"/>
      <site site="EDCR_EDCR_ring1"/>
      <site site="EDCR_EDCR_ring2"/>
      <site site="EDCR_p3"/>
      <site site="EDCR_p4"/>
      <site site="EDCR_p5"/>
      <site site="EDCR_p6"/>
      <site site="EDCR_p7"/>
      <site site="EDCR_p8"/>
      <site site="EDCR_p9"/>
    </spatial>
    <spatial name="EDCM" class="muscle">  <!-- wrist: through the centre of the EDCM torus -->
      <site site="EDCM_p0"/>
      <site site="EDCM_p1"/>
      <site site="EDCM_p2"/>
      <site site="EDCM_EDCM_ring"/>
      <site site="EDCM_p3"/>
      <site site="EDCM_p4"/>
      <site site="EDCM_p5"/>
      <site site="EDCM_p6"/>
      <site site="EDCM_p7"/>
      <site site="EDCM_p8"/>
      <site site="EDCM_p9"/>
      <site site="EDCM_p10"/>
    </spatial>
    <spatial name="EDCI" class="muscle">  <!-- wrist: through the EDCI torus at its tangent points -->
      <site site="EDCI_p0"/>
      <site site="EDCI_p1"/>
      <site site="EDCI_p2"/>
      <site site="EDCI_EDCI_ring1"/>
      <site site="EDCI_EDCI_ring2"/>
      <site site="EDCI_p3"/>
      <site site="EDCI_p4"/>
      <site site="EDCI_p5"/>
      <site site="EDCI_p6"/>
      <site site="EDCI_p7"/>
      <site site="EDCI_p8"/>
      <site site="EDCI_p9"/>
    </spatial>
    <spatial name="ECU" class="muscle">  <!-- wrist: through the ECU torus at its tangent points -->
      <site site="ECU_p0"/>
      <site site="ECU_p1"/>
      <site site="ECU_p2"/>
      <site site="ECU_p3"/>
      <site site="ECU_p4"/>
      <site site="ECU_ECU_ring1"/>
      <site site="ECU_ECU_ring2"/>
      <site site="ECU_p5"/>
    </spatial>
    <spatial name="FCU" class="muscle">  <!-- wrist: through the FCU torus at its tangent points -->
      <site site="FCU_p0"/>
      <geom geom="Elbow_PT_ECRL_FCU_wrap" sidesite="Elbow_PT_ECRL_FCU_side"/>
      <site site="FCU_p1"/>
      <site site="FCU_p2"/>
      <site site="FCU_FCU_ring1"/>
      <site site="FCU_FCU_ring2"/>
      <site site="FCU_p3"/>
    </spatial>
    <spatial name="FCR" class="muscle">  <!-- wrist: through the FCR torus at its tangent points -->
      <site site="FCR_p0"/>
      <geom geom="Elbow_PT_ECRL_FCR_wrap" sidesite="Elbow_PT_ECRL_FCR_side"/>
      <site site="FCR_p1"/>
      <site site="FCR_FCR_ring1"/>
      <site site="FCR_FCR_ring2"/>
      <site site="FCR_p2"/>
    </spatial>
    <spatial name="FPL" class="muscle">  <!-- wrist: over the FPL surface -->
      <site site="FPL_p0"/>
      <site site="FPL_p1"/>
      <site site="FPL_p2"/>
      <site site="FPL_p3"/>
      <geom geom="FPL_carpal_wrap" sidesite="FPL_carpal_side"/>
      <site site="FPL_p4"/>
      <site site="FPL_p5"/>
      <site site="FPL_p6"/>
      <site site="FPL_p7"/>
      <site site="FPL_p8"/>
      <site site="FPL_p9"/>
      <site site="FPL_p10"/>
    </spatial>
    <spatial name="FDSL" class="muscle">  <!-- wrist: over the FDS surface -->
      <site site="FDSL_p0"/>
      <geom geom="Elbow_PT_ECRL_FDSL_wrap" sidesite="Elbow_PT_ECRL_FDSL_side"/>
      <site site="FDSL_p1"/>
      <geom geom="FDS_carpal_wrap" sidesite="FDS_carpal_side"/>
      <site site="FDSL_p2"/>
      <site site="FDSL_p3"/>
      <site site="FDSL_p4"/>
      <site site="FDSL_p5"/>
      <site site="FDSL_p6"/>
      <site site="FDSL_p7"/>
    </spatial>
    <spatial name="FDSR" class="muscle">  <!-- wrist: over the FDS surface -->
      <site site="FDSR_p0"/>
      <geom geom="Elbow_PT_ECRL_FDSR_wrap" sidesite="Elbow_PT_ECRL_FDSR_side"/>
      <site site="FDSR_p1"/>
      <geom geom="FDS_carpal_wrap" sidesite="FDS_carpal_side"/>
      <site site="FDSR_p2"/>
      <site site="FDSR_p3"/>
      <site site="FDSR_p4"/>
      <site site="FDSR_p5"/>
      <site site="FDSR_p6"/>
      <site site="FDSR_p7"/>
    </spatial>
    <spatial name="FDSM" class="muscle">  <!-- wrist: over the FDS surface -->
      <site site="FDSM_p0"/>
      <site site="FDSM_p1"/>
      <geom geom="FDS_carpal_wrap" sidesite="FDS_carpal_side"/>
      <site site="FDSM_p2"/>
      <site site="FDSM_p3"/>
      <site site="FDSM_p4"/>
      <site site="FDSM_p5"/>
      <site site="FDSM_p6"/>
      <site site="FDSM_p7"/>
      <site site="FDSM_p8"/>
    </spatial>
    <spatial name="FDSI" class="muscle">  <!-- wrist: over the FDS surface -->
      <site site="FDSI_p0"/>
      <site site="FDSI_p1"/>
      <geom geom="FDS_carpal_wrap" sidesite="FDS_carpal_side"/>
      <site site="FDSI_p2"/>
      <site site="FDSI_p3"/>
      <site site="FDSI_p4"/>
      <site site="FDSI_p5"/>
      <site site="FDSI_p6"/>
      <site site="FDSI_p7"/>
      <site site="FDSI_p8"/>
    </spatial>
  </tendon>
  <actuator>
    <muscle name="BIClong" tendon="BIClong" force="525.1" lengthrange="0.326357 0.445220"/>
    <muscle name="BICshort" tendon="BICshort" force="316.8" lengthrange="0.263246 0.419302"/>
    <muscle name="BRA" tendon="BRA" force="1177.37" lengthrange="0.098965 0.145715"/>
    <muscle name="BRD" tendon="BRD" force="276" lengthrange="0.172252 0.332155"/>
    <muscle name="TRIlong" tendon="TRIlong" force="771.8" lengthrange="0.251111 0.377892"/>
    <muscle name="TRIlat" tendon="TRIlat" force="717.5" lengthrange="0.166610 0.221152"/>
    <muscle name="TRImed" tendon="TRImed" force="717.5" lengthrange="0.154238 0.208780"/>
    <muscle name="ANC" tendon="ANC" force="283.2" lengthrange="0.021505 0.052909"/>
    <muscle name="PT" tendon="PT" force="557.2" lengthrange="0.126963 0.158091"/>
    <muscle name="ECRL" tendon="ECRL" force="337.3" lengthrange="0.253820 0.356885"/>
    <muscle name="ECRB" tendon="ECRB" force="252.5" lengthrange="0.266719 0.298841"/>
    <muscle name="EDCL" tendon="EDCL" force="39.4" lengthrange="0.376624 0.420647"/>
    <muscle name="EDCR" tendon="EDCR" force="109.2" lengthrange="0.398214 0.435957"/>
    <muscle name="EDCM" tendon="EDCM" force="94.4" lengthrange="0.422957 0.437199"/>
    <muscle name="EDCI" tendon="EDCI" force="48.8" lengthrange="0.415619 0.430060"/>
    <muscle name="ECU" tendon="ECU" force="192.9" lengthrange="0.266200 0.330781"/>
    <muscle name="FCU" tendon="FCU" force="479.8" lengthrange="0.272241 0.327921"/>
    <muscle name="FCR" tendon="FCR" force="407.9" lengthrange="0.277888 0.315450"/>
    <muscle name="FPL" tendon="FPL" force="201" lengthrange="0.231094 0.277228"/>
    <muscle name="FDSL" tendon="FDSL" force="75.3" lengthrange="0.348281 0.388325"/>
    <muscle name="FDSR" tendon="FDSR" force="171.2" lengthrange="0.363816 0.399956"/>
    <muscle name="FDSM" tendon="FDSM" force="258.8" lengthrange="0.347681 0.368139"/>
    <muscle name="FDSI" tendon="FDSI" force="162.5" lengthrange="0.337649 0.362020"/>
  </actuator>
</mujoco>
