"""ModelReference: how a worker process loads a model again, and model_fingerprint, the one digest.

A model package's model (the paper's arm) and a MuJoCo model loaded by name or from an MJCF
file (with its locked and balanced coordinates and added sites) are referenced; the reference
loads an equal model (same fingerprint) in a fresh process, a changed file or a model changed in
memory is refused naming the file, and a model that exists only in memory (an MjSpec, an
MjModel, a model rebuilt after loading) is refused by ModelReference.of, saying what to do.
"""

from __future__ import annotations

import hashlib
import importlib.util
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import mujoco
import numpy as np
import pandas as pd
import pytest

import limbsim
from limbsim.model.model import Model
from limbsim.model.musculoskeletal import SiteSpec
from limbsim.model.reference import ModelReference, model_fingerprint
from limbsim.studies.batch.record import read_record, record_path
from limbsim.studies.batch.study import solve_batch
from test_batch_any_model import SLED_XML  # a sled, an elbow and a coupled wrist; five muscles

needs_myo = pytest.mark.skipif(
    importlib.util.find_spec("myo_sim") is None,
    reason='MyoSuite models need the myo extra: pip install -e ".[myo]" (myo-sim 0.2.3)')

TIP = SiteSpec("tip", "hand", (0.08, 0.0, 0.0))


@pytest.fixture
def sled_path(tmp_path):
    path = tmp_path / "sled.xml"
    path.write_text(SLED_XML)
    return path


def _loaded_in_worker(reference: ModelReference) -> tuple:
    """What a worker process sees of the model it loads again (a task of a spawned pool)."""
    model = reference.load("Do something else.")
    return (model_fingerprint(model), model.locked, model.balanced, model.site_names,
            model.source)


def test_a_package_models_reference_loads_the_same_model_and_refuses_an_edit() -> None:
    model = limbsim.load_model(centre_of_mass="reference")
    ref = ModelReference.of(model)
    assert dict(ref.load_options)["centre_of_mass"] == "reference"
    again = ref.load("Do something else.")
    assert model_fingerprint(again) == ref.sha256 == model_fingerprint(model)
    assert ref.sha256 != ModelReference.of(limbsim.load_model()).sha256  # the option counts
    m = again.mj_model
    m.body_mass[m.nbody - 1] *= 2.0  # changed in memory after the reference was taken (the hand)
    assert model_fingerprint(again) != ref.sha256
    edited = ModelReference(ref.source, ref.load_options, model_fingerprint(again))
    with pytest.raises(ValueError, match=r"loads as another model in this worker.*Do something"):
        edited.load("Do something else.")


def test_a_mujoco_models_reference_loads_an_equal_model_in_a_fresh_process(sled_path) -> None:
    model = limbsim.load_model(sled_path, locked=["sled"], sites=[TIP])
    ref = ModelReference.of(model)
    assert ref.source == str(sled_path.resolve())
    assert dict(ref.load_options) == {"locked": ("sled",), "balanced": ("elbow",),
                                      "sites": (("tip", "hand", (0.08, 0.0, 0.0)),)}
    plain = ModelReference.of(limbsim.load_model(sled_path))
    assert plain.sha256 != ref.sha256  # the added site is in the compiled model
    with ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn")) as pool:
        digest, locked, balanced, sites, source = pool.submit(_loaded_in_worker, ref).result()
    assert digest == ref.sha256 == model_fingerprint(model)
    assert (locked, balanced) == (("sled",), ("elbow",)) and "tip" in sites
    assert source == str(sled_path.resolve())


@needs_myo
def test_a_named_models_reference_loads_it_by_name_in_a_fresh_process() -> None:
    elbow = limbsim.load_model("myoelbow")
    ref = ModelReference.of(elbow)
    assert ref.source == "myoelbow"
    with ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn")) as pool:
        digest, _, balanced, _, _ = pool.submit(_loaded_in_worker, ref).result()
    assert digest == ref.sha256 and balanced == elbow.balanced


def test_a_changed_mjcf_file_is_refused_naming_the_file(sled_path) -> None:
    ref = ModelReference.of(limbsim.load_model(sled_path))
    sled_path.write_text(SLED_XML.replace('mass="2.0"', 'mass="2.5"'))  # the sled is heavier now
    with pytest.raises(ValueError, match=rf"{sled_path.resolve()} loads as another model in this "
                                         rf"worker.*the file changed.*Do something else"):
        ref.load("Do something else.")


def test_a_model_changed_in_memory_after_loading_is_refused_when_loaded_again(sled_path) -> None:
    model = limbsim.load_model(sled_path)
    model.mj_model.body_mass[1] *= 2.0
    ref = ModelReference.of(model)  # taken of the changed model: its file gives another one
    with pytest.raises(ValueError, match=rf"{sled_path.resolve()} loads as another model.*changed "
                                         r"in memory after loading"):
        ref.load("Do something else.")


@pytest.mark.parametrize("source", ["spec", "mj_model", "rebuilt"])
def test_a_model_that_exists_only_in_memory_is_refused_by_of(source, sled_path) -> None:
    if source == "spec":
        model = limbsim.load_model(mujoco.MjSpec.from_string(SLED_XML))
    elif source == "mj_model":
        model = limbsim.load_model(mujoco.MjModel.from_xml_string(SLED_XML))
    else:  # read from a file, then rebuilt from its MjModel: no file says how
        loaded = limbsim.load_model(sled_path)
        model = Model(loaded.mj_model, source=loaded.source, balanced=("elbow",))
    with pytest.raises(ValueError, match=rf"{model.source} exists only in this process.*Save it as "
                                         r"an MJCF file.*processes=1"):
        ModelReference.of(model)


def test_the_batch_record_keeps_compiled_model_sha256_the_digest_of_the_mjb_image(
        tmp_path, sled_path) -> None:
    """The record's field is the SHA-256 of MuJoCo's mjb image, as records written before the one
    fingerprint hold it (so that their resume still matches), and model_fingerprint's value."""
    out = tmp_path / "r.csv"
    solve_batch(pd.DataFrame({"elbow_deg": [30.0]}), model=sled_path, load_site="tip",
                sites=[TIP], loads=5.0, out=out)
    model = limbsim.load_model(sled_path, sites=[TIP])
    image = np.zeros(mujoco.mj_sizeModel(model.mj_model), dtype=np.uint8)
    mujoco.mj_saveModel(model.mj_model, None, image)
    recorded = read_record(record_path(out)).settings["compiled_model_sha256"]
    assert recorded == hashlib.sha256(image.tobytes()).hexdigest() == model_fingerprint(model)
