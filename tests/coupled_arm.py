"""A small arm with a coupled shoulder girdle and MuJoCo's own muscles, loaded from inline MJCF.

A shoulder girdle joint ("girdle") follows the shoulder through a nonlinear polynomial; a free
body is held by the world. Muscles: a spatial one across girdle and shoulder, elbow flexor and
extensor, a biarticular one, one on a fixed tendon and one on the elbow joint (gear 0.04, force
from scale / acc0). An unactuated spatial tendon with stiffness is a ligament, another without
stiffness is inert; the shoulder has a joint spring. The spatial muscles' length ranges are
given (a sweep of both joint ranges spans them); MuJoCo computes those of the other two.

Shared by tests/test_musculoskeletal.py (the arm as it is) and tests/test_statics_paths.py
(with the girdle's coupling made nonlinear or linear).
"""

NONLINEAR_RHYTHM = "0 0.4 -0.15 0.05 0"
"""The girdle's angle as a polynomial of the shoulder's (MuJoCo's ``polycoef``): T = dq/dz changes
with the shoulder angle."""

LINEAR_RHYTHM = "0 0.4 0 0 0"
"""A linear coupling: T = dq/dz is the same everywhere."""

_ARM_TEMPLATE = """
<mujoco model="coupled_arm">
  <compiler angle="radian"/>
  <option gravity="0 0 -9.81"/>
  <worldbody>
    <site name="origin_chest" pos="0.02 0 0.05"/>
    <body name="girdle">
      <joint name="girdle" type="hinge" axis="0 1 0" range="-1 1"/>
      <geom type="sphere" size="0.03" mass="0.5"/>
      <site name="origin_girdle" pos="0.03 0 0.02"/>
      <body name="upper">
        <joint name="shoulder" type="hinge" axis="0 1 0" range="-0.5 2.0" stiffness="2" springref="0.3"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.03" mass="2"/>
        <site name="upper_front" pos="0.03 0 -0.12"/>
        <site name="upper_back" pos="-0.03 0 -0.06"/>
        <site name="upper_low_front" pos="0.025 0 -0.2"/>
        <body name="fore" pos="0 0 -0.3">
          <joint name="elbow" type="hinge" axis="0 -1 0" range="0 2.4"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.28" size="0.02" mass="1.2"/>
          <site name="fore_front" pos="0.02 0 -0.05"/>
          <site name="fore_back" pos="-0.02 0 0.03"/>
          <site name="hand" pos="0 0 -0.28"/>
        </body>
      </body>
    </body>
    <body name="loose" pos="1 0 0">
      <freejoint name="loose"/>
      <geom type="box" size="0.05 0.05 0.05" mass="1"/>
    </body>
  </worldbody>
  <equality>
    <joint name="rhythm" joint1="girdle" joint2="shoulder" polycoef="{rhythm}"/>
  </equality>
  <tendon>
    <spatial name="t_deltoid"><site site="origin_chest"/><site site="upper_front"/></spatial>
    <spatial name="t_flexor"><site site="upper_low_front"/><site site="fore_front"/></spatial>
    <spatial name="t_extensor"><site site="upper_back"/><site site="fore_back"/></spatial>
    <spatial name="t_biarticular"><site site="origin_girdle"/><site site="fore_front"/></spatial>
    <spatial name="ligament" stiffness="300" springlength="0.05"><site site="upper_back"/><site site="fore_back"/></spatial>
    <spatial name="marker_string"><site site="origin_chest"/><site site="hand"/></spatial>
    <fixed name="t_fixed"><joint joint="elbow" coef="0.02"/></fixed>
  </tendon>
  <actuator>
    <muscle name="deltoid" tendon="t_deltoid" force="1500" lengthrange="0.11 0.18"/>
    <muscle name="flexor" tendon="t_flexor" force="600" lengthrange="0.05 0.155"/>
    <muscle name="extensor" tendon="t_extensor" force="500" lengthrange="0.21 0.28"/>
    <muscle name="biarticular" tendon="t_biarticular" force="300" lengthrange="0.25 0.39"/>
    <muscle name="fixed_flexor" tendon="t_fixed" force="200"/>
    <muscle name="joint_flexor" joint="elbow" gear="0.04" force="-1" scale="50"/>
  </actuator>
</mujoco>
"""


def arm_xml(rhythm: str = NONLINEAR_RHYTHM) -> str:
    """The arm's MJCF with the girdle following the shoulder by the polynomial ``rhythm``."""
    return _ARM_TEMPLATE.replace("{rhythm}", rhythm)


ARM_XML = arm_xml()
