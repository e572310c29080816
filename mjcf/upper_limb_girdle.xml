<!--
  limbsim: three-segment right upper limb (arm, forearm, hand), anatomical routing (supinated forearm): reference via points, elbow wrapping surfaces, two-hinge wrist (radiocarpal and midcarpal).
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
    <numeric name="reference_com_hand" data="0.0069078 -0.001329 -0.041984"/>
    <numeric name="tendon_slack_length_BIClong" data="0.270656"/>
    <numeric name="tendon_slack_length_BICshort" data="0.192310"/>
    <numeric name="tendon_slack_length_BRA" data="0.053465"/>
    <numeric name="tendon_slack_length_BRD" data="0.133045"/>
    <numeric name="tendon_slack_length_TRIlong" data="0.143011"/>
    <numeric name="tendon_slack_length_TRIlat" data="0.098011"/>
    <numeric name="tendon_slack_length_TRImed" data="0.090812"/>
    <numeric name="tendon_slack_length_ANC" data="0.018011"/>
    <numeric name="tendon_slack_length_PT" data="0.098047"/>
    <numeric name="tendon_slack_length_ECRL" data="0.243912"/>
    <numeric name="tendon_slack_length_ECRB" data="0.222293"/>
    <numeric name="tendon_slack_length_EDCL" data="0.321373"/>
    <numeric name="tendon_slack_length_EDCR" data="0.352666"/>
    <numeric name="tendon_slack_length_EDCM" data="0.354978"/>
    <numeric name="tendon_slack_length_EDCI" data="0.354418"/>
    <numeric name="tendon_slack_length_ECU" data="0.228544"/>
    <numeric name="tendon_slack_length_FCU" data="0.264959"/>
    <numeric name="tendon_slack_length_FCR" data="0.244166"/>
    <numeric name="tendon_slack_length_FPL" data="0.197042"/>
    <numeric name="tendon_slack_length_FDSL" data="0.336098"/>
    <numeric name="tendon_slack_length_FDSR" data="0.325955"/>
    <numeric name="tendon_slack_length_FDSM" data="0.293470"/>
    <numeric name="tendon_slack_length_FDSI" data="0.273782"/>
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
      <site name="thorax_origin" pos="0.017555 0.17 0.007" class="joint_site"/>
      <body name="clavicle" pos="0.02388 0.144535 0.01393">
        <inertial pos="0 0 0" mass="1e-06" diaginertia="1e-10 1e-10 1e-10"/>
        <joint name="girdle_sternoclavicular_r2" class="bisector" axis="0.0153 0.1451 0.989299" range="-0.760267118629 0.253422372876"/>
        <joint name="girdle_sternoclavicular_r3" class="bisector" axis="-0.994473 0.104997 0" range="-0.10733775947 0.322013278409"/>
        <body name="clavphant" pos="-0.01433 -0.135535 0.02007">
          <inertial pos="0 0 0" mass="1e-06" diaginertia="1e-10 1e-10 1e-10"/>
          <joint name="girdle_unrotscap_r3" class="bisector" axis="-0.994473 0.104997 0" range="-0.322013278409 0.10733775947"/>
          <joint name="girdle_unrotscap_r2" class="bisector" axis="0.0153 0.1451 0.989299" range="-0.253422372876 0.760267118629"/>
          <body name="scapula" pos="0 0 0">
            <inertial pos="0 0 0" mass="1e-06" diaginertia="1e-10 1e-10 1e-10"/>
            <joint name="girdle_acromioclavicular_r2" class="bisector" axis="0.157095 0.279291 0.947269" range="-0.153938627504 0.0513128758346"/>
            <joint name="girdle_acromioclavicular_r3" class="bisector" axis="-0.754084 -0.585487 0.297594" range="-0.414692617884 1.24407785365"/>
            <joint name="girdle_acromioclavicular_r1" class="bisector" axis="0.6377 -0.7611 0.1186" range="-0.186401478272 0.559204434817"/>
            <site name="BIClong_p0" pos="-0.03123 0.01305 -0.02353" class="path"/>
            <site name="BIClong_p1" pos="-0.02094 0.00461 -0.01309" class="path"/>
            <site name="BICshort_p0" pos="0.01268 0.02625 -0.03931" class="path"/>
            <site name="BICshort_p1" pos="0.00093 0.01593 -0.06704" class="path"/>
            <site name="TRIlong_p0" pos="-0.04565 0.01377 -0.04073" class="path"/>
      <body name="arm" pos="-0.00955 -0.009 -0.034">
        <inertial pos="0.003055 0.00615 -0.1452" mass="1.9976" diaginertia="0.0175059 0.0175059 0.00175059"/>
        <joint name="girdle_unrothum_r1" class="bisector" axis="0.6377 -0.7611 0.1186" range="-0.559204434817 0.186401478272"/>
        <joint name="girdle_unrothum_r3" class="bisector" axis="-0.754084 -0.585487 0.297594" range="-1.24407785365 0.414692617884"/>
        <joint name="girdle_unrothum_r2" class="bisector" axis="0.157095 0.279291 0.947269" range="-0.0513128758346 0.153938627504"/>
        <site name="shoulder_centre" class="joint_site"/>
        <joint name="shoulder" range="-1.0471975512 3.14159265359"/>
        <geom name="arm_bone" class="bone" fromto="0 0 0 0.00611 0.0123 -0.2904"/>
        <site name="arm_com" pos="0.003055 0.00615 -0.1452"/>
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
          <geom name="Elbow_PT_ECRL_FCU_wrap" class="wrap" type="cylinder" size="0.00779278 0.05" pos="0.003 0.0069 -0.2872" quat="0.76138 0.644224 -0.0726312 0"/>
          <site name="Elbow_PT_ECRL_FCU_side" pos="0.0207928 0.0069 -0.2872" class="side"/>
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
        <body name="forearm" pos="0.00611 0.0123 -0.2904">
          <inertial pos="0.004365 -0.03143 -0.12576" mass="1.3389" diaginertia="0.00827148 0.00827148 0.000827148"/>
          <joint name="elbow" axis="0.0494 -0.998108 0.0366" range="0 2.61799387799"/>
          <geom name="forearm_bone" class="bone" fromto="0 0 0 0.00873 -0.06286 -0.25152"/>
          <site name="elbow_centre" class="joint_site"/>
          <site name="forearm_com" pos="0.004365 -0.03143 -0.12576"/>
          <site name="BIClong_p8" pos="0.01417 -0.01728 -0.03851" class="path"/>
          <site name="BIClong_p9" pos="0.0075 -0.02179 -0.04839" class="path"/>
          <site name="BICshort_p5" pos="0.01417 -0.01728 -0.03851" class="path"/>
          <site name="BICshort_p6" pos="0.0075 -0.02179 -0.04839" class="path"/>
          <site name="BRA_p3" pos="-0.00321 -0.0009 -0.0239" class="path"/>
          <site name="BRD_p1" pos="-0.00511 -0.06886 -0.13654" class="path"/>
          <site name="BRD_p2" pos="0.00842 -0.08446 -0.22802" class="path"/>
          <site name="TRIlong_p4" pos="-0.02191 0.00078 0.01046" class="path"/>
          <site name="TRIlat_p4" pos="-0.02191 0.00078 0.01046" class="path"/>
          <site name="TRImed_p4" pos="-0.02191 0.00078 0.01046" class="path"/>
          <site name="ANC_p1" pos="-0.02533 -0.006 -0.00124" class="path"/>
          <site name="PT_p1" pos="0.00845 0.01432 -0.03373" class="path"/>
          <site name="PT_p2" pos="0.01883 -0.00506 -0.06086" class="path"/>
          <site name="PT_p3" pos="0.00385 -0.0531 -0.10239" class="path"/>
          <site name="PT_p4" pos="-0.00434 -0.05661 -0.1188" class="path"/>
          <site name="ECRL_p1" pos="-0.00872 -0.06586 -0.14467" class="path"/>
          <site name="ECRL_p2" pos="-0.00308 -0.08679 -0.24545" class="path"/>
          <site name="ECRB_p1" pos="-0.00534 -0.06254 -0.14071" class="path"/>
          <site name="ECRB_p2" pos="-0.00742 -0.07904 -0.23793" class="path"/>
          <site name="EDCL_p1" pos="-0.00456 -0.03627 -0.05129" class="path"/>
          <site name="EDCL_p2" pos="-0.00496 -0.05306 -0.23518" class="path"/>
          <site name="EDCR_p1" pos="-0.00588 -0.03769 -0.05237" class="path"/>
          <site name="EDCR_p2" pos="-0.01147 -0.05212 -0.23681" class="path"/>
          <site name="EDCM_p1" pos="-0.0057 -0.0382 -0.05186" class="path"/>
          <site name="EDCM_p2" pos="-0.01092 -0.05761 -0.23573" class="path"/>
          <site name="EDCI_p1" pos="-0.0053 -0.03729 -0.05159" class="path"/>
          <site name="EDCI_p2" pos="-0.01067 -0.05853 -0.23551" class="path"/>
          <site name="ECU_p1" pos="-0.01392 -0.02947 -0.03201" class="path"/>
          <site name="ECU_p2" pos="-0.01706 -0.02868 -0.05428" class="path"/>
          <site name="ECU_p3" pos="-0.01794 -0.03278 -0.09573" class="path"/>
          <site name="ECU_p4" pos="-0.00307 -0.02943 -0.24134" class="path"/>
          <site name="ECU_ECU_ring1" pos="-0.00113 -0.03062 -0.25207" class="path"/>
          <site name="ECU_ECU_ring2" pos="-0.0003 -0.03152 -0.25486" class="path"/>
          <site name="FCU_p1" pos="0.01868 -0.04155 -0.19327" class="path"/>
          <site name="FCU_p2" pos="0.02132 -0.05359 -0.23172" class="path"/>
          <site name="FCR_p1" pos="0.02914 -0.06331 -0.22573" class="path"/>
          <site name="FPL_p0" pos="-0.0042 -0.03952 -0.10611" class="path"/>
          <site name="FPL_p1" pos="-9e-05 -0.05051 -0.14568" class="path"/>
          <site name="FPL_p2" pos="0.00522 -0.0571 -0.18899" class="path"/>
          <site name="FPL_p3" pos="0.01643 -0.08157 -0.23808" class="path"/>
          <site name="FDSL_p1" pos="0.02395 -0.05275 -0.19481" class="path"/>
          <site name="FDSR_p1" pos="0.02327 -0.05463 -0.19419" class="path"/>
          <site name="FDSM_p0" pos="-0.0067 0.00191 -0.02713" class="path"/>
          <site name="FDSM_p1" pos="0.02177 -0.05796 -0.19446" class="path"/>
          <site name="FDSI_p0" pos="-0.00677 0.00137 -0.02819" class="path"/>
          <site name="FDSI_p1" pos="0.02039 -0.06034 -0.19356" class="path"/>
          <body name="proximal_row" pos="0.00873 -0.06286 -0.25152">
            <inertial pos="0 0 0" mass="1e-06" diaginertia="1e-10 1e-10 1e-10"/>
            <joint name="wrist_bisector" class="bisector" axis="-0.110933 -0.979119 -0.170354" range="-0.610865238198 0.698131700798"/>
            <site name="wrist_centre" class="joint_site"/>
            <geom name="FPL_carpal_wrap" class="wrap" type="cylinder" size="0.01 0.03" pos="0.00667502 -0.0194034 -0.0224425" quat="0.7207 0.690823 -0.0579236 0"/>
            <site name="FPL_carpal_side" pos="0.0216184 -0.0206684 -0.0227505" class="side"/>
            <geom name="FDS_carpal_wrap" class="wrap" type="cylinder" size="0.0125 0.03" pos="0.00105918 -0.00176988 -0.00545272" quat="0.732666 0.678509 -0.0531655 0"/>
            <site name="FDS_carpal_side" pos="0.0183169 -0.00292509 -0.00279088" class="side"/>
            <site name="ECRL_ECRL_ring1" pos="-0.01147 -0.02432 -0.00801" class="path"/>
            <site name="ECRL_ECRL_ring2" pos="-0.01103 -0.02438 -0.01054" class="path"/>
            <site name="ECRB_ECRB_ring1" pos="-0.01519 -0.01384 -0.01215" class="path"/>
            <site name="ECRB_ECRB_ring2" pos="-0.01391 -0.01336 -0.01619" class="path"/>
            <site name="EDCL_EDCL_ring1" pos="-0.01371 0.01257 -0.00625" class="path"/>
            <site name="EDCL_EDCL_ring2" pos="-0.01328 0.01278 -0.00893" class="path"/>
            <site name="EDCR_EDCR_ring1" pos="-0.01558 0.00891 -0.01263" class="path"/>
            <site name="EDCR_EDCR_ring2" pos="-0.01546 0.00887 -0.01323" class="path"/>
            <site name="EDCM_EDCM_ring" pos="-0.0173389 -0.000767548 -0.0141977" class="path"/>
            <site name="EDCI_EDCI_ring1" pos="-0.0169 -0.00828 -0.01406" class="path"/>
            <site name="EDCI_EDCI_ring2" pos="-0.01683 -0.00851 -0.01466" class="path"/>
            <site name="FCU_FCU_ring1" pos="0.01735 0.01059 -0.01125" class="path"/>
            <site name="FCU_FCU_ring2" pos="0.01692 0.01089 -0.01501" class="path"/>
            <site name="FCR_FCR_ring1" pos="0.01854 -0.0046 -0.00141" class="path"/>
            <site name="FCR_FCR_ring2" pos="0.01845 -0.00472 -0.00181" class="path"/>
            <body name="hand" pos="-0.00025 -0.00553 -0.01474">
              <inertial pos="5e-05 -0.00098 -0.02549" mass="0.582" diaginertia="0.000341061 0.000341061 3.41061e-05"/>
              <joint name="wrist" axis="0.073264 -0.989697 0.123013" range="-1.2217304764 1.3962634016"/>
              <joint name="wrist_midcarpal" class="bisector" axis="0.073264 -0.989697 0.123013" range="-0.698131700798 0.610865238198"/>
              <site name="midcarpal_centre" class="joint_site"/>
              <geom name="hand_bone" class="bone" fromto="0.00025 0.00553 0.01474 -0.00015 -0.00749 -0.06572"/>
              <site name="hand_com" pos="5e-05 -0.00098 -0.02549"/>
              <site name="hand_end" pos="-0.00015 -0.00749 -0.06572" size="0.005" rgba="0 0 0 1"/>
              <site name="ECRL_p3" pos="-0.00288 -0.01932 -0.01994" class="path"/>
              <site name="ECRB_p3" pos="-0.00688 -0.00626 -0.01184" class="path"/>
              <site name="EDCL_p3" pos="0.00432 0.02001 -0.04614" class="path"/>
              <site name="EDCL_p4" pos="0.00569 0.01886 -0.0492" class="path"/>
              <site name="EDCL_p5" pos="0.01894 0.01724 -0.06626" class="path"/>
              <site name="EDCL_p6" pos="0.03756 0.01029 -0.07548" class="path"/>
              <site name="EDCL_p7" pos="0.04819 0.00425 -0.07369" class="path"/>
              <site name="EDCL_p8" pos="0.05579 -0.00557 -0.06867" class="path"/>
              <site name="EDCL_p9" pos="0.05771 -0.00893 -0.06705" class="path"/>
              <site name="EDCR_p3" pos="-0.00168 0.00978 -0.05757" class="path"/>
              <site name="EDCR_p4" pos="-0.00356 0.00811 -0.06038" class="path"/>
              <site name="EDCR_p5" pos="0.01402 0.00844 -0.07216" class="path"/>
              <site name="EDCR_p6" pos="0.03431 -0.00035 -0.08385" class="path"/>
              <site name="EDCR_p7" pos="0.04579 -0.00576 -0.08242" class="path"/>
              <site name="EDCR_p8" pos="0.0571 -0.01508 -0.07197" class="path"/>
              <site name="EDCR_p9" pos="0.05961 -0.01787 -0.06914" class="path"/>
              <site name="EDCM_p3" pos="-0.00757 -0.00597 -0.05396" class="path"/>
              <site name="EDCM_p4" pos="-0.00678 -0.00501 -0.05699" class="path"/>
              <site name="EDCM_p5" pos="0.00462 -0.00978 -0.07667" class="path"/>
              <site name="EDCM_p6" pos="0.03029 -0.01923 -0.08833" class="path"/>
              <site name="EDCM_p7" pos="0.04333 -0.02242 -0.08867" class="path"/>
              <site name="EDCM_p8" pos="0.05879 -0.02646 -0.07563" class="path"/>
              <site name="EDCM_p9" pos="0.06383 -0.02781 -0.06939" class="path"/>
              <site name="EDCM_p10" pos="0.06662 -0.02885 -0.06593" class="path"/>
              <site name="EDCI_p3" pos="-0.00985 -0.02034 -0.04676" class="path"/>
              <site name="EDCI_p4" pos="-0.00652 -0.02483 -0.05572" class="path"/>
              <site name="EDCI_p5" pos="0.0046 -0.02773 -0.07442" class="path"/>
              <site name="EDCI_p6" pos="0.02485 -0.03843 -0.08557" class="path"/>
              <site name="EDCI_p7" pos="0.04155 -0.04014 -0.08497" class="path"/>
              <site name="EDCI_p8" pos="0.05388 -0.03799 -0.07474" class="path"/>
              <site name="EDCI_p9" pos="0.06027 -0.03666 -0.07009" class="path"/>
              <site name="ECU_p5" pos="0.00316 0.02098 -0.01594" class="path"/>
              <site name="FCU_p3" pos="0.00984 0.01856 -0.01846" class="path"/>
              <site name="FCR_p2" pos="0.00665 -0.013 -0.01645" class="path"/>
              <site name="FPL_p5" pos="0.0237 -0.01432 -0.01763" class="path"/>
              <site name="FPL_p6" pos="0.02558 -0.01867 -0.02112" class="path"/>
              <site name="FPL_p7" pos="0.02666 -0.02747 -0.0269" class="path"/>
              <site name="FPL_p8" pos="0.03775 -0.03326 -0.04697" class="path"/>
              <site name="FPL_p9" pos="0.04605 -0.04102 -0.05554" class="path"/>
              <site name="FPL_p10" pos="0.05126 -0.04234 -0.06622" class="path"/>
              <site name="FDSL_p2" pos="0.01552 0.00111 -0.0121" class="path"/>
              <site name="FDSL_p3" pos="0.01318 0.01559 -0.04322" class="path"/>
              <site name="FDSL_p4" pos="0.02676 0.01452 -0.05848" class="path"/>
              <site name="FDSL_p5" pos="0.03716 0.01007 -0.06941" class="path"/>
              <site name="FDSL_p6" pos="0.04614 0.00463 -0.06786" class="path"/>
              <site name="FDSL_p7" pos="0.04753 0.00368 -0.06757" class="path"/>
              <site name="FDSR_p2" pos="0.01529 -0.00036 -0.01148" class="path"/>
              <site name="FDSR_p3" pos="0.00702 0.00445 -0.05204" class="path"/>
              <site name="FDSR_p4" pos="0.0192 0.00652 -0.0657" class="path"/>
              <site name="FDSR_p5" pos="0.03575 3e-05 -0.0765" class="path"/>
              <site name="FDSR_p6" pos="0.04472 -0.0048 -0.07576" class="path"/>
              <site name="FDSR_p7" pos="0.0496 -0.00829 -0.07438" class="path"/>
              <site name="FDSM_p2" pos="0.01573 -0.00797 -0.01097" class="path"/>
              <site name="FDSM_p3" pos="0.00585 -0.00806 -0.03217" class="path"/>
              <site name="FDSM_p4" pos="0.00713 -0.01116 -0.0553" class="path"/>
              <site name="FDSM_p5" pos="0.01321 -0.01282 -0.07016" class="path"/>
              <site name="FDSM_p6" pos="0.02858 -0.02033 -0.08335" class="path"/>
              <site name="FDSM_p7" pos="0.04161 -0.02153 -0.08202" class="path"/>
              <site name="FDSM_p8" pos="0.04901 -0.02378 -0.07779" class="path"/>
              <site name="FDSI_p2" pos="0.0156 -0.01004 -0.01066" class="path"/>
              <site name="FDSI_p3" pos="0.00493 -0.01441 -0.03626" class="path"/>
              <site name="FDSI_p4" pos="0.00283 -0.02298 -0.04907" class="path"/>
              <site name="FDSI_p5" pos="0.01368 -0.02576 -0.0695" class="path"/>
              <site name="FDSI_p6" pos="0.02978 -0.03524 -0.08067" class="path"/>
              <site name="FDSI_p7" pos="0.03847 -0.03503 -0.07975" class="path"/>
              <site name="FDSI_p8" pos="0.04055 -0.03482 -0.07839" class="path"/>
              <body name="FPL_p4_slider" pos="0.0141118 -0.0174787 0.0127116">
                <inertial pos="0 0 0" mass="1e-06" diaginertia="1e-10 1e-10 1e-10"/>
                <joint name="FPL_p4_slide" class="bisector" type="slide" axis="0.580715 0.199214 -0.789357" range="-0.00154461 0.0109648"/>
                <site name="FPL_p4" class="path"/>
              </body>
            </body>
          </body>
        </body>
      </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <joint name="wrist_bisector" joint1="wrist_bisector" joint2="wrist" polycoef="0 0.5 0 0 0" solref="0.004 1"/>
    <joint name="wrist_midcarpal" joint1="wrist_midcarpal" joint2="wrist" polycoef="0 -0.5 0 0 0" solref="0.004 1"/>
    <joint name="girdle_sternoclavicular_r2" joint1="girdle_sternoclavicular_r2" joint2="shoulder" polycoef="0 -0.24200054 0 0 0" solref="0.004 1"/>
    <joint name="girdle_sternoclavicular_r3" joint1="girdle_sternoclavicular_r3" joint2="shoulder" polycoef="0 0.10250001 0 0 0" solref="0.004 1"/>
    <joint name="girdle_unrotscap_r3" joint1="girdle_unrotscap_r3" joint2="shoulder" polycoef="0 -0.10250001 0 0 0" solref="0.004 1"/>
    <joint name="girdle_unrotscap_r2" joint1="girdle_unrotscap_r2" joint2="shoulder" polycoef="0 0.24200054 0 0 0" solref="0.004 1"/>
    <joint name="girdle_acromioclavicular_r2" joint1="girdle_acromioclavicular_r2" joint2="shoulder" polycoef="0 -0.049000187 0 0 0" solref="0.004 1"/>
    <joint name="girdle_acromioclavicular_r3" joint1="girdle_acromioclavicular_r3" joint2="shoulder" polycoef="0 0.39600228 0 0 0" solref="0.004 1"/>
    <joint name="girdle_acromioclavicular_r1" joint1="girdle_acromioclavicular_r1" joint2="shoulder" polycoef="0 0.1780003 0 0 0" solref="0.004 1"/>
    <joint name="girdle_unrothum_r1" joint1="girdle_unrothum_r1" joint2="shoulder" polycoef="0 -0.1780003 0 0 0" solref="0.004 1"/>
    <joint name="girdle_unrothum_r3" joint1="girdle_unrothum_r3" joint2="shoulder" polycoef="0 -0.39600228 0 0 0" solref="0.004 1"/>
    <joint name="girdle_unrothum_r2" joint1="girdle_unrothum_r2" joint2="shoulder" polycoef="0 0.049000187 0 0 0" solref="0.004 1"/>
    <joint name="FPL_p4_slide" joint1="FPL_p4_slide" joint2="wrist" polycoef="0 0.00504175497612 0.00434821356269 -0.000563649966878 -0.000820260619485" solref="0.004 1"/>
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
    <muscle name="BIClong" tendon="BIClong" force="525.1" lengthrange="0.322503 0.431424"/>
    <muscle name="BICshort" tendon="BICshort" force="316.8" lengthrange="0.262641 0.409140"/>
    <muscle name="BRA" tendon="BRA" force="1177.37" lengthrange="0.098973 0.145715"/>
    <muscle name="BRD" tendon="BRD" force="276" lengthrange="0.201301 0.334681"/>
    <muscle name="TRIlong" tendon="TRIlong" force="771.8" lengthrange="0.261816 0.383288"/>
    <muscle name="TRIlat" tendon="TRIlat" force="717.5" lengthrange="0.166610 0.221172"/>
    <muscle name="TRImed" tendon="TRImed" force="717.5" lengthrange="0.154238 0.208799"/>
    <muscle name="ANC" tendon="ANC" force="283.2" lengthrange="0.021505 0.052924"/>
    <muscle name="PT" tendon="PT" force="557.2" lengthrange="0.141119 0.172243"/>
    <muscle name="ECRL" tendon="ECRL" force="337.3" lengthrange="0.272822 0.344784"/>
    <muscle name="ECRB" tendon="ECRB" force="252.5" lengthrange="0.263861 0.302387"/>
    <muscle name="EDCL" tendon="EDCL" force="39.4" lengthrange="0.379231 0.415498"/>
    <muscle name="EDCR" tendon="EDCR" force="109.2" lengthrange="0.393211 0.441596"/>
    <muscle name="EDCM" tendon="EDCM" force="94.4" lengthrange="0.406734 0.456352"/>
    <muscle name="EDCI" tendon="EDCI" force="48.8" lengthrange="0.402799 0.447867"/>
    <muscle name="ECU" tendon="ECU" force="192.9" lengthrange="0.286523 0.308246"/>
    <muscle name="FCU" tendon="FCU" force="479.8" lengthrange="0.266719 0.332998"/>
    <muscle name="FCR" tendon="FCR" force="407.9" lengthrange="0.273107 0.336683"/>
    <muscle name="FPL" tendon="FPL" force="201" lengthrange="0.233191 0.274599"/>
    <muscle name="FDSL" tendon="FDSL" force="75.3" lengthrange="0.338925 0.410375"/>
    <muscle name="FDSR" tendon="FDSR" force="171.2" lengthrange="0.355589 0.422298"/>
    <muscle name="FDSM" tendon="FDSM" force="258.8" lengthrange="0.345076 0.385992"/>
    <muscle name="FDSI" tendon="FDSI" force="162.5" lengthrange="0.337928 0.378508"/>
  </actuator>
</mujoco>
