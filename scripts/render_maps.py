"""Regenerate renders/strength_map.png and renders/effort_map.png (the README's "Maps").

    .venv/bin/pip install -e ".[maps]"
    .venv/bin/python scripts/render_maps.py

The same maps as `limbsim map strength --step 0.02 --load 19.6` and `limbsim map effort --step
0.02 --load 19.6`, computed in this process (the maps do not depend on the executor).
"""

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from limbsim.studies.maps import study as maps
from limbsim.studies.maps.plot import plot_map

RENDERS = Path(__file__).resolve().parents[1] / "renders"
STEP_M = 0.02
LOAD_N = 19.6  # 2 kg

if __name__ == "__main__":
    with ThreadPoolExecutor(max_workers=1) as one:
        strength = maps.strength_map(STEP_M, executor=one)
        effort = maps.effort_map(LOAD_N, STEP_M, executor=one)
    print(plot_map(strength, RENDERS / "strength_map.png", highlight=LOAD_N))
    print(plot_map(effort, RENDERS / "effort_map.png"))
