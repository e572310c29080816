"""A loaded model, every source alike: what it holds, and its postures as MuJoCo's qpos.

This module reads only what the compiled MJCF says; it knows no joint, muscle or site name.
:func:`load_musculoskeletal` takes an MJCF path, an ``mujoco.MjSpec``, an ``mujoco.MjModel``
or one of the names in :data:`NAMED_MODELS` (MyoSuite's models, from the optional ``myo-sim``
package: ``pip install -e ".[myo]"``), and returns a :class:`Model` with:

* **coordinates**: the hinge and slide joints (rad or m). A joint driven by an active joint
  equality (``<equality><joint joint1="c" joint2="d" polycoef="c0 c1 c2 c3 c4"/>``) is a
  :class:`Coupling` follower: MuJoCo's own constraint is
  ``q_c - q0_c = c0 + c1 x + c2 x² + c3 x³ + c4 x⁴`` with ``x = q_d - q0_d`` and ``q0`` the
  model's ``qpos0``, and limbsim evaluates it at every posture (it is nonlinear in general). The
  remaining hinge and slide joints are the *independent* coordinates ``z``; the full
  configuration is ``q = phi(z)`` and ``T = dq/dz`` (:meth:`Model.coordinate_jacobian`)
  is the chain rule through the polynomials. Free and ball joints, and the independent
  coordinates the user locks, are *held by the world*; the *balanced* coordinates, whose
  torque the muscles must supply, are the rest (or those the user names).
* **muscles** (:class:`Muscle`): every actuator whose gain type is ``muscle``, on any
  transmission (spatial or fixed tendon, joint), with ``F0`` as the compiled model holds it
  (with ``force="-1"`` MuJoCo keeps ``gainprm[2] = -1`` and uses ``F0 = scale / acc0`` at run
  time; :attr:`Muscle.fmax_N` is that value), the optimal length, ``actuator_lengthrange`` and
  the gear.
* **passive structures** (:class:`PassiveStructure`): joint springs, springs on actuated tendons,
  and every unactuated tendon (a *ligament* when it has stiffness or limits).

Contacts are disabled in the model this module compiles (``opt.disableflags`` gets
``mjDSBL_CONTACT``): static optimisation balances the muscles against gravity, external loads
and passive structures, and bone-on-bone contact forces of the rest pose are not part of that.
Equality constraints other than joint couplings (connect, weld, tendon, flex) are not
supported and are reported as an error naming the constraint.
"""

from __future__ import annotations

import copy
import functools
import math
import numbers
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from limbsim.model.elements import ANGLE_TOLERANCE_RAD
from limbsim.model.joint_equality import polycoef_value
from limbsim.model.elements import (RANGE_TOLERANCE, SITE_LISTING, Coordinate,
                                    CoordinateKind, Coupling, PassiveKind, PassiveStructure,
                                    PolynomialFollower, element_name, in_range)
from limbsim.model.discovery import discover_couplings, discover_muscles, discover_passive, scalar_joints
from limbsim.model.package import ModelPackage
from limbsim.muscles.mujoco_muscle import MuscleCurveTable
from limbsim.model.named_models import NamedModel
from limbsim.names import checked_names, unknown_name_hint

__all__ = ["Model"]

_FLOAT64 = np.dtype(np.float64)  # the dtype of every float64 array (told apart by `is`)


class Model:
    """A compiled MuJoCo model with its coordinates, couplings, muscles and passive structures.

    Every source loads into one: the paper's arm (built by its model package,
    :mod:`limbsim.models.paper_arm`), MyoSuite's models by name, an MJCF path, an ``MjSpec`` or an
    ``MjModel`` (:func:`limbsim.load_model`). The compiled ``MjModel`` is its own copy (contacts
    disabled, see the module docstring); do not edit it.

    A posture is ``{coordinate: value}`` (unnamed coordinates at their default) or an array of
    every independent coordinate's value in :attr:`coordinate_names` order (``joint_names``,
    the same names): :meth:`qpos` takes either, :meth:`qpos_of` a batch of arrays.

    Attributes:
        mj_model: the compiled model.
        source: a description of where it came from (path or model name).
        path: the MJCF file it was read from, or None (a named model, an ``MjSpec``, an ``MjModel``).
        coordinates: (Z,) the independent hinge and slide joints, in joint order.
        couplings: the active joint equalities, in the order they are evaluated (drivers first).
        muscles: (K,) the muscle actuators, in actuator order.
        passive_structures: joint springs, tendon springs and unactuated tendons.
        held_joints: free and ball joints (held by the world; not coordinates).
        locked: names of the independent coordinates the user locks (held by the world).
        balanced: (J,) names of the coordinates the muscles balance.
        named: the named model's defaults (:mod:`limbsim.model.named_models`) when it was loaded by
            name, else None.
        package: what the model package that built it adds (:class:`~limbsim.model.package.
            ModelPackage`: Hill-type muscle parameters, default curves and bounds, segment-angle
            convention, how to load it again), or None for a model read from MuJoCo alone.
        default_load_site: the site a load acts at unless another is named (a named model's or
            a package's; None for any other model).
        added_sites: the sites added when it was loaded (``load_model(..., sites=...)``), so that
            a worker process loads the same model again (:mod:`limbsim.model.reference`).
    """

    def __init__(self, mj_model: mujoco.MjModel, *, source: str, locked: Sequence[str] = (),
                 balanced: Sequence[str] | None = None, named: NamedModel | None = None,
                 package: ModelPackage | None = None, path: str | Path | None = None,
                 added_sites: Sequence[Any] = ()) -> None:
        self.mj_model = mj_model
        self.added_sites = tuple(added_sites)
        self.source = source
        self.path = Path(path) if path is not None else None
        self.named = named
        self.package = package
        if named is not None:
            self.default_load_site: str | None = named.load_site
        elif package is not None and package.load_sites:
            self.default_load_site = package.load_sites[0]
        else:
            self.default_load_site = None
        scalar, held = scalar_joints(mj_model)
        self._scalar = scalar
        self.held_joints = tuple(held)
        couplings = discover_couplings(mj_model, scalar, source)
        self.couplings = couplings
        self._coupling_of = {c.follower: c for c in couplings}
        self.coordinates = tuple(c for n, c in scalar.items() if n not in self._coupling_of)
        self._index = {c.name: i for i, c in enumerate(self.coordinates)}
        self.muscles = discover_muscles(mj_model, source)
        self.passive_structures = discover_passive(mj_model, scalar)
        self.locked = tuple(self._independent_names(locked, "locked"))
        if balanced is None:  # a named model's or package's own set, or every coordinate; less the locked
            default = (named.balanced if named is not None else package.balanced if package is not None
                       else self.coordinate_names)
            chosen = [n for n in self._independent_names(default, "balanced") if n not in self.locked]
        else:
            chosen = self._independent_names(balanced, "balanced")
            overlap = sorted(set(chosen) & set(self.locked))
            if overlap:
                raise ValueError(f"Coordinates {overlap} are both locked and balanced; a coordinate is "
                                 f"either held by the world (locked) or by the muscles (balanced).")
        if not chosen:
            raise ValueError(f"No coordinate is left to balance in {source}: all of "
                             f"{[c.name for c in self.coordinates]} are locked.")
        self.balanced = tuple(chosen)
        self._balanced_columns = np.array([self._index[n] for n in self.balanced], dtype=int)

    def _independent_names(self, names: Sequence[str], what: str) -> list[str]:
        """``locked=`` or ``balanced=`` checked as every entry point checks them (:mod:`limbsim.names`)."""
        role = "to balance" if what == "balanced" else "to lock"
        return list(checked_names(names, self._index, argument=what, kind="coordinate", role=role,
                                  unknown=lambda name: self._check_settable(name, f"{what} coordinate"),
                                  allow_empty=what == "locked"))

    def _check_settable(self, name: str, what: str) -> None:
        if name in self._index:
            return
        if name in self._coupling_of:
            coupling = self._coupling_of[name]
            if coupling.driver is None:
                raise ValueError(f"{what.capitalize()} {name!r} is held at a fixed value by equality "
                                 f"{coupling.name!r}; it cannot be set or balanced.")
            raise ValueError(f"{what.capitalize()} {name!r} is driven by {coupling.driver!r} through "
                             f"coupling {coupling.name!r}; set {coupling.driver!r} instead.")
        if name in self.held_joints:
            raise ValueError(f"Joint {name!r} is a free or ball joint, held by the world; only hinge and "
                             f"slide joints are coordinates.")
        raise ValueError(f"Unknown {what} {name!r} in {self.source}; "
                         f"{unknown_name_hint(name, list(self._index) + list(self._coupling_of), kinds='coordinates')}")

    # ------------------------------------------------------------------ names and sizes

    @functools.cached_property
    def coordinate_names(self) -> tuple[str, ...]:
        """(Z,) names of the independent coordinates."""
        return tuple(c.name for c in self.coordinates)

    @functools.cached_property
    def muscle_names(self) -> tuple[str, ...]:
        """(K,) muscle names."""
        return tuple(mu.name for mu in self.muscles)

    @property
    def muscle_actuator_ids(self) -> np.ndarray:
        """(K,) MuJoCo actuator ids of the muscles."""
        return self._muscle_actuator_ids.copy()

    @functools.cached_property
    def _muscle_actuator_ids(self) -> np.ndarray:
        ids = np.array([mu.actuator_id for mu in self.muscles], dtype=int)
        ids.setflags(write=False)
        return ids

    @functools.cached_property
    def _muscles_are_actuators(self) -> bool:
        """True when the muscles are actuators 0..nu-1 in order (no row selection needed)."""
        return bool(np.array_equal(self._muscle_actuator_ids, np.arange(self.mj_model.nu)))

    @property
    def default_balanced(self) -> tuple[str, ...]:
        """The coordinates the muscles balance: those chosen when loading (``balanced=``)."""
        return self.balanced

    @property
    def balanced_columns(self) -> np.ndarray:
        """(J,) indices of the balanced coordinates among :attr:`coordinates`."""
        return self._balanced_columns.copy()

    @property
    def ligaments(self) -> tuple[PassiveStructure, ...]:
        """The unactuated tendons (ligaments, and inert ones)."""
        return tuple(p for p in self.passive_structures
                     if p.kind in (PassiveKind.LIGAMENT, PassiveKind.INERT_TENDON))

    def coordinate(self, name: str) -> Coordinate:
        """The independent coordinate or coupled joint called ``name``."""
        if name not in self._scalar:
            self._check_settable(name, "coordinate")  # not a scalar joint: raises, naming why
        return self._scalar[name]

    @functools.cached_property
    def site_names(self) -> tuple[str, ...]:
        """The names of the model's sites, in site order."""
        return tuple(element_name(self.mj_model, mujoco.mjtObj.mjOBJ_SITE, s, "site") for s in range(self.mj_model.nsite))

    @functools.cached_property
    def body_names(self) -> tuple[str, ...]:
        """The names of the model's bodies, in body order (the world first)."""
        return tuple(element_name(self.mj_model, mujoco.mjtObj.mjOBJ_BODY, b, "body") for b in range(self.mj_model.nbody))

    def site_id(self, name: str) -> int:
        """The MuJoCo id of a site, with the nearest names suggested when it does not exist."""
        site = mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_SITE, name)
        if site < 0:
            names = self.site_names
            default = (f" Its default load site is {self.default_load_site!r}."
                       if self.default_load_site is not None else "")
            listed = (f"load sites are {', '.join(self.package.load_sites)}; "
                      if self.package is not None and self.package.load_sites else "")
            raise ValueError(f"Unknown site {name!r} in {self.source}; {listed}"
                             f"{unknown_name_hint(name, names, kinds='sites', listing=SITE_LISTING)}"
                             f"{default} Add one with SiteSpec(name, body, pos) when loading.")
        return site

    def coordinates_moving_body(self, body: str | int) -> tuple[str, ...]:
        """The independent coordinates that move a body (by name or id), in coordinate order.

        These are the coordinates of the hinge and slide joints between the body and the world,
        a coupled joint counted as the coordinate that drives it; free and ball joints are held
        by the world and count for none. The world body, and a body welded to it, give ``()``.
        """
        m = self.mj_model
        b = body if isinstance(body, (int, np.integer)) else mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body)
        if not 0 <= int(b) < m.nbody:
            raise ValueError(f"Unknown body {body!r} in {self.source}; "
                             f"{unknown_name_hint(str(body), self.body_names, kinds='bodies')}")
        moving: set[str] = set()
        b = int(b)
        while b > 0:
            for j in range(int(m.body_jntadr[b]), int(m.body_jntadr[b]) + int(m.body_jntnum[b])):
                name = element_name(m, mujoco.mjtObj.mjOBJ_JOINT, j, "joint")
                while name in self._coupling_of:  # a follower moves with its driver
                    name = self._coupling_of[name].driver
                if name in self._index:
                    moving.add(name)
            b = int(m.body_parentid[b])
        return tuple(c for c in self.coordinate_names if c in moving)

    def load_site_id(self, name: str) -> int:
        """:meth:`site_id` of a site that carries a load: one on a body some balanced coordinate moves.

        Raises:
            ValueError: an unknown site (the nearest names suggested), or one on a body that no
                balanced coordinate moves (the world body, the torso of an arm whose shoulder is
                not balanced): the world would hold such a load and the muscles feel nothing
                of it, so a load there is refused rather than ignored.
        """
        cached = self._load_sites.get(name)
        if cached is not None:
            return cached
        site = self.site_id(name)
        m = self.mj_model
        body = int(m.site_bodyid[site])
        moving = self.coordinates_moving_body(body)
        if not set(moving) & set(self.balanced):
            body_name = element_name(m, mujoco.mjtObj.mjOBJ_BODY, body, "body")
            moved_by = (f"only {', '.join(moving)} move{'s' if len(moving) == 1 else ''} it, and the "
                        f"world holds {'it' if len(moving) == 1 else 'them'}" if moving
                        else "no coordinate moves it")
            raise ValueError(
                f"A load at site {name!r} acts on body {body_name!r}, which none of the balanced "
                f"coordinates ({', '.join(self.balanced)}) moves ({moved_by}): the muscles would "
                f"hold nothing of it. Put the load at a site on a body the balanced coordinates "
                f"move, or balance a coordinate that moves {body_name!r}.")
        self._load_sites[name] = site
        return site

    @functools.cached_property
    def _load_sites(self) -> dict[str, int]:
        """The sites :meth:`load_site_id` has accepted, by name (the balanced set is fixed)."""
        return {}

    # ------------------------------------------------------------------ postures

    def qpos(self, posture: Mapping[str, float] | Sequence[float] | np.ndarray | None = None) -> np.ndarray:
        """Returns the full configuration for a posture given by named coordinates or as an array.

        Args:
            posture: ``{coordinate name: value}`` in rad (hinge) or m (slide); unnamed
                coordinates stay at the model's default (``qpos0``). Coupled joints follow their
                drivers. Or an array (Z,) of every independent coordinate's value, checked by
                :meth:`check_joint_angles`.

        Returns:
            (nq,) ``qpos``.

        Raises:
            ValueError: an unknown name (the nearest are suggested), a coupled joint (its driver
                is named), a free or ball joint, a non-finite value or one outside the joint's
                range, or an unnamed coordinate whose default is outside its range (MuJoCo
                allows ``qpos0`` outside a joint's range; a posture there is one no value
                given for it would be accepted at).
        """
        if posture is not None and not isinstance(posture, Mapping):
            return self.qpos_of(self.check_joint_angles(posture))
        q = self._default_qpos.copy()
        posture = posture or {}
        scalar = self._scalar
        for name, value in posture.items():
            q[scalar[name].qpos_index] = self.checked_value(name, value)
        for c in self._defaults_outside:
            if c.name in posture:
                continue
            unit = "rad" if c.kind is CoordinateKind.HINGE else "m"
            raise ValueError(
                f"Coordinate {c.name!r} is not in the posture, and its default (the model's qpos0, "
                f"{c.default:g} {unit}) is outside its range [{c.range[0]:g}, {c.range[1]:g}] "
                f"{unit}; give it a value inside the range.")
        flat = self._flat_couplings
        if flat is not None:  # no driver is itself a follower: every follower at once
            followers, drivers, driver_default, follower_default, coefficients = flat
            x = q[drivers] - driver_default
            value = coefficients[-1]  # Horner's scheme from the highest degree any coupling has
            for c in coefficients[-2::-1]:
                value = value * x + c
            q[followers] = follower_default + value
            return q
        for follower, coupling, driver in self._coupling_slots:
            q[follower] = coupling.follower_value(q[driver] if driver >= 0 else 0.0)
        return q

    def qpos_many(self, postures: Sequence[Mapping[str, float] | None]) -> np.ndarray:
        """(N, nq) :meth:`qpos` of N postures ``{coordinate: value}``, row i equal to
        ``qpos(postures[i])`` to the bit: at once where the rows name the same coordinates and
        the couplings are one level (MyoSuite's), else row by row.

        Raises:
            ValueError: as :meth:`qpos`, for the first bad row, its index named.
        """
        n = len(postures)
        out = np.empty((n, self.mj_model.nq))
        keys = tuple(postures[0] or {}) if n else ()
        flat = self._flat_couplings
        same = (flat is not None or not self.couplings) and all(
            tuple(p or {}) == keys for p in postures)
        values = None
        if same and keys:
            try:
                for name in keys:
                    self._check_settable(name, "coordinate")
                values = np.array([[p[k] for k in keys] for p in postures], dtype=float)
            except (TypeError, ValueError):
                values = None  # the row-by-row path names the bad row and value
        if values is not None and not self.defaults_out_of_range(keys):
            coords = [self._scalar[k] for k in keys]
            low = np.array([-np.inf if c.range is None else c.range[0] for c in coords])
            high = np.array([np.inf if c.range is None else c.range[1] for c in coords])
            if np.all(np.isfinite(values)) and np.all(values >= low - RANGE_TOLERANCE) \
                    and np.all(values <= high + RANGE_TOLERANCE):
                out[:] = self._default_qpos
                out[:, [c.qpos_index for c in coords]] = np.minimum(np.maximum(values, low), high)
                if flat is not None:  # Horner's scheme of qpos, on every row at once
                    followers, drivers, driver_default, follower_default, coefficients = flat
                    x = out[:, drivers] - driver_default
                    value = coefficients[-1]
                    for c in coefficients[-2::-1]:
                        value = value * x + c
                    out[:, followers] = follower_default + value
                return out
        for i, posture in enumerate(postures):
            try:
                out[i] = self.qpos(posture)
            except ValueError as exc:
                raise ValueError(f"Posture {i}: {exc}") from None
        return out

    @functools.cached_property
    def _flat_couplings(self) -> tuple[np.ndarray, ...] | None:
        """The couplings as arrays when no driver is itself a follower (one level, as in
        MyoSuite's models), else None: (follower qpos indices, driver qpos indices, driver
        defaults, follower defaults, (D + 1, C) polycoef rows c0..cD up to the highest degree D
        of any coupling: MyoSuite's are linear, and the rows of zeros above D would add nothing
        to Horner's scheme but operations). A coupling without a driver (a joint held at a
        fixed value) keeps the loop."""
        followers = {c.follower for c in self.couplings}
        if not self.couplings or any(c.driver is None or c.driver in followers for c in self.couplings):
            return None
        coefficients = np.array([c.polycoef for c in self.couplings], dtype=float).T
        degree = max([0] + [d for d in range(1, len(coefficients)) if coefficients[d].any()])
        return (np.array([self._scalar[c.follower].qpos_index for c in self.couplings], dtype=int),
                np.array([self._scalar[c.driver].qpos_index for c in self.couplings], dtype=int),
                np.array([c.driver_default for c in self.couplings]),
                np.array([c.follower_default for c in self.couplings]),
                coefficients[:degree + 1].copy())

    @functools.cached_property
    def _default_qpos(self) -> np.ndarray:
        """(nq,) ``qpos0`` with each independent coordinate's default as :meth:`qpos` takes it (a
        default within RANGE_TOLERANCE of a limit is that limit; one farther out is left, and
        :meth:`qpos` refuses a posture that does not name it)."""
        q = np.array(self.mj_model.qpos0, dtype=float)
        for c in self.coordinates:
            inside = in_range(c, c.default)
            if inside is not None:
                q[c.qpos_index] = inside
        q.setflags(write=False)
        return q

    @functools.cached_property
    def _balanced_qpos(self) -> np.ndarray:
        """(J,) qpos indices of the balanced coordinates."""
        return np.array([self._scalar[n].qpos_index for n in self.balanced], dtype=int)

    @functools.cached_property
    def _defaults_outside(self) -> tuple[Coordinate, ...]:
        return self.defaults_out_of_range()

    @functools.cached_property
    def _coupling_slots(self) -> tuple[tuple[int, Coupling, int], ...]:
        """(follower qpos index, coupling, driver qpos index or -1), drivers first."""
        return tuple((self._scalar[c.follower].qpos_index, c,
                      self._scalar[c.driver].qpos_index if c.driver is not None else -1)
                     for c in self.couplings)

    @functools.cached_property
    def _unit_jacobian(self) -> np.ndarray:
        """(nv x Z) the independent coordinates' unit rows of ``T`` (read-only)."""
        jac = np.zeros((self.mj_model.nv, len(self.coordinates)))
        for i, c in enumerate(self.coordinates):
            jac[c.dof_index, i] = 1.0
        jac.setflags(write=False)
        return jac

    @functools.cached_property
    def _jacobian_slots(self) -> tuple[tuple[int, Coupling, int, int], ...]:
        """(follower dof, coupling, driver qpos index, driver dof) of the couplings with a driver."""
        return tuple((self._scalar[c.follower].dof_index, c, self._scalar[c.driver].qpos_index,
                      self._scalar[c.driver].dof_index) for c in self.couplings if c.driver is not None)

    @functools.cached_property
    def muscle_curve_table(self) -> MuscleCurveTable:
        """MuJoCo's curves of the muscles (:class:`limbsim.muscles.mujoco_muscle.MuscleCurveTable`),
        built once: ``muscle_curve_table.at(data.actuator_length[muscle_actuator_ids])``."""
        return MuscleCurveTable(self.mj_model, self.muscle_actuator_ids, names=self.muscle_names)

    def checked_value(self, name: str, value: float) -> float:
        """The value [rad or m] an independent coordinate takes for ``value``, checked against its range.

        Raises:
            ValueError: an unknown name (the nearest suggested), a coupled joint (its driver
                named), a free or ball joint, a value that is not a finite number or is outside
                the joint's range.
        """
        self._check_settable(name, "coordinate")
        c = self._scalar[name]
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"Coordinate {name!r} needs a number (rad or m); got {value!r}.") from None
        if not math.isfinite(v):
            raise ValueError(f"Coordinate {name!r} needs a finite value; got {value!r}.")
        inside = in_range(c, v)
        if inside is None:
            unit = "rad" if c.kind is CoordinateKind.HINGE else "m"
            raise ValueError(
                f"{v:.9g} {unit} is outside the range of {name!r}, [{c.range[0]:.9g}, {c.range[1]:.9g}] "
                f"{unit} (by more than {RANGE_TOLERANCE:g} {unit}); choose a value inside it.")
        return inside

    def defaults_out_of_range(self, given: Iterable[str] = ()) -> tuple[Coordinate, ...]:
        """The independent coordinates not in ``given`` whose default (``qpos0``) is outside their range."""
        given = set(given)
        return tuple(c for c in self.coordinates if c.name not in given and in_range(c, c.default) is None)

    def coordinate_jacobian(self, qpos: np.ndarray) -> np.ndarray:
        """Returns ``T = dq/dz`` (nv x Z): how each dof moves with each independent coordinate.

        An independent coordinate's dof row is a unit row; a follower's row is its driver's row
        times the polynomial's derivative at the driver's value (the chain rule, evaluated at
        this posture); rows of free and ball joints are zero (the world holds them). Generalised
        forces map to the independent coordinates as ``T^T f``.

        Args:
            qpos: (nq,) a configuration that satisfies the couplings (from :meth:`qpos`).
        """
        jac = self._unit_jacobian.copy()
        flat = self._flat_jacobian
        if flat is not None:  # one level of couplings: every follower row at once
            rows, driver_q, driver_dofs, driver_default, coefficients = flat
            x = qpos[driver_q] - driver_default
            _, c1, c2, c3, c4 = coefficients
            jac[rows] = ((((4.0 * c4 * x + 3.0 * c3) * x + 2.0 * c2) * x + c1))[:, None] * jac[driver_dofs]
            return jac
        for row, coupling, driver_q, driver_dof in self._jacobian_slots:
            jac[row] = coupling.derivative(float(qpos[driver_q])) * jac[driver_dof]
        return jac

    @functools.cached_property
    def _flat_jacobian(self) -> tuple[np.ndarray, ...] | None:
        """:attr:`_jacobian_slots` as arrays when no driver is itself a follower, else None."""
        slots = self._jacobian_slots
        followers = {c.follower for c in self.couplings}
        if not slots or any(c.driver in followers for _, c, _, _ in slots):
            return None
        return (np.array([row for row, _, _, _ in slots], dtype=int),
                np.array([q for _, _, q, _ in slots], dtype=int),
                np.array([dof for _, _, _, dof in slots], dtype=int),
                np.array([c.driver_default for _, c, _, _ in slots]),
                np.array([c.polycoef for _, c, _, _ in slots], dtype=float).T.copy())

    def new_data(self) -> mujoco.MjData:
        """A fresh ``MjData`` for :attr:`mj_model`."""
        return mujoco.MjData(self.mj_model)

    def __repr__(self) -> str:
        return (f"Model({self.source!r}: {len(self.coordinates)} independent coordinates, "
                f"{len(self.couplings)} couplings, {len(self.muscles)} muscles, "
                f"{len(self.balanced)} balanced)")

    # ------------------------------------------------------------------ postures as arrays

    @property
    def joint_names(self) -> tuple[str, ...]:
        """(Z,) the independent coordinates, the order of a posture array (:attr:`coordinate_names`)."""
        return self.coordinate_names

    @functools.cached_property
    def joint_ranges_rad(self) -> np.ndarray:
        """(Z, 2) lower and upper limit of each independent coordinate (read-only; rad or m). A
        hinge the MJCF leaves unlimited gets one full turn, ``[-pi, pi]``, so that any
        orientation can be asked for and an angle still means one posture; an unlimited slide
        gets ``[-inf, inf]``."""
        ranges = np.array([c.range if c.range is not None
                           else (-math.pi, math.pi) if c.kind is CoordinateKind.HINGE
                           else (-math.inf, math.inf) for c in self.coordinates], dtype=float).reshape(-1, 2)
        ranges.setflags(write=False)
        return ranges

    @functools.cached_property
    def _accepted_ranges(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(lowest, highest) value each coordinate may take, as Python floats (the check of
        one posture compares them to ``tolist()``'s floats: no numpy call per coordinate); an
        unlimited coordinate's are the largest finite floats, so that +-inf fails the test."""
        lo, hi = self.joint_ranges_rad.T
        big = float(np.finfo(float).max)
        return (tuple(np.maximum(lo - ANGLE_TOLERANCE_RAD, -big).tolist()),
                tuple(np.minimum(hi + ANGLE_TOLERANCE_RAD, big).tolist()))

    def check_joint_angles(self, joint_angles_rad: Sequence[float] | np.ndarray) -> np.ndarray:
        """A posture array (Z,) checked: real, finite and inside :attr:`joint_ranges_rad` (a value
        :data:`~limbsim.model.elements.ANGLE_TOLERANCE_RAD` outside counts as on the edge).
        Returns a float copy.

        Raises:
            ValueError: naming the coordinate, its value and its range, or the shape expected.
        """
        z = joint_angles_rad
        names = self.coordinate_names
        if type(z) is np.ndarray and z.dtype is _FLOAT64 and z.shape == (len(names),):
            # the common case: the values against the ranges in Python (NaN fails it)
            lowest, highest = self._accepted_ranges
            for v, lo, hi in zip(z.tolist(), lowest, highest):
                if not lo <= v <= hi:
                    break
            else:
                return z.copy()
        q = real_array(z)
        listed = ", ".join(names[:8]) + (", ..." if len(names) > 8 else "")
        if q is None:
            raise ValueError(f"Joint angles {z!r} are not real numbers; give ({listed}) in radians "
                             f"(metres for a slide) as floats.")
        if q.shape != (len(names),):
            raise ValueError(f"Joint angles need shape ({len(names)},) for ({listed}); got shape {q.shape}.")
        convention = (" Joint angles are relative to the parent segment; for the model's absolute "
                      "segment rotations use segment_to_joint_angles (CLI: --segment-angles)."
                      if self.package is not None and self.package.segment_to_joint_angles is not None
                      else "")
        for c, v, (lo, hi) in zip(self.coordinates, q, self.joint_ranges_rad):
            if not math.isfinite(v):
                raise ValueError(f"Joint angle {c.name}={v} is not a finite number; give radians.")
            if v < lo - ANGLE_TOLERANCE_RAD or v > hi + ANGLE_TOLERANCE_RAD:
                if c.kind is CoordinateKind.HINGE:
                    raise ValueError(
                        f"Joint angle {c.name}={v:.6g} rad ({_decimals(math.degrees(v), 2)} deg) is "
                        f"outside its range [{_decimals(lo, 4)}, {_decimals(hi, 4)}] rad "
                        f"([{_decimals(math.degrees(lo), 1)}, {_decimals(math.degrees(hi), 1)}] deg)."
                        f"{convention}")
                raise ValueError(f"Coordinate {c.name}={v:.6g} m is outside its range "
                                 f"[{_decimals(lo, 4)}, {_decimals(hi, 4)}] m.")
        return q

    def segment_to_joint_angles(self, segment_angles_rad: Sequence[float] | np.ndarray) -> np.ndarray:
        """The model package's segment-angle convention: absolute segment rotations (..., Z) ->
        joint angles (..., Z), rad (the paper's arm: ``(arm, forearm, hand)`` -> ``(shoulder,
        elbow, wrist)``). Not checked against the ranges.

        Raises:
            ValueError: the model has no such convention (only a model package gives one).
        """
        convert = self.package.segment_to_joint_angles if self.package is not None else None
        if convert is None:
            raise ValueError(f"{self.source} has no segment-angle convention (a model package such "
                             f"as the paper's arm gives one); give its joint angles instead.")
        return convert(segment_angles_rad)

    def qpos_of(self, joint_angles_rad: np.ndarray) -> np.ndarray:
        """MuJoCo's qpos (..., nq) of posture arrays (..., Z) not checked again: each coordinate
        at its value, the locked and held joints at their defaults, every follower at its
        coupling's polynomial of its driver."""
        z = np.asarray(joint_angles_rad, dtype=float)
        out = np.empty(z.shape[:-1] + (self.mj_model.nq,))
        out[...] = self._default_qpos
        out[..., self._coordinate_qpos] = z
        for follower, coupling, driver in self._coupling_slots:
            x = out[..., driver] - coupling.driver_default if driver >= 0 else 0.0
            out[..., follower] = coupling.follower_default + polycoef_value(coupling.polycoef, x)
        return out

    @functools.cached_property
    def _coordinate_qpos(self) -> np.ndarray:
        return np.array([c.qpos_index for c in self.coordinates], dtype=int)

    @functools.cached_property
    def coupling(self) -> np.ndarray:
        """(nv, Z) the linear part of ``qvel = coupling_at(q) @ coordinate_rates`` (read-only):
        unit rows for the coordinates, a linear follower's fraction of its driver's row (a
        bisector's 0.5), zero rows for polynomial followers and held joints."""
        jac = np.array(self._unit_jacobian)
        for row, coupling, _, driver_dof in self._jacobian_slots:
            c0, _, c2, c3, c4 = coupling.polycoef
            if c0 == 0.0 and c2 == c3 == c4 == 0.0:
                jac[row] = coupling.polycoef[1] * jac[driver_dof]
        jac.setflags(write=False)
        return jac

    def coupling_at(self, joint_angles_rad: np.ndarray) -> np.ndarray:
        """(nv, Z) ``qvel = coupling_at(q) @ coordinate_rates`` at a posture array (Z,): the chain
        rule of moment arms and torques (:meth:`coordinate_jacobian` at :meth:`qpos_of`)."""
        if all(not any(c.polycoef[i] for i in (0, 2, 3, 4)) for c in self.couplings):
            return self.coupling
        return self.coordinate_jacobian(self.qpos_of(joint_angles_rad))

    @functools.cached_property
    def followers(self) -> tuple[PolynomialFollower, ...]:
        """The couplings that are not a fixed fraction of their driver (``c0 = c2 = c3 = c4 = 0``),
        each driven by an independent coordinate; :attr:`coupling` has zero rows for them.

        Raises:
            ValueError: such a coupling whose driver or follower has a nonzero ``qpos0`` or whose
                driver is itself a follower (the record's polynomial starts at 0 of an
                independent coordinate; :meth:`qpos_of` and :meth:`coordinate_jacobian` take
                any coupling).
        """
        out = []
        for c in self.couplings:
            if c.driver is not None and not any(c.polycoef[i] for i in (0, 2, 3, 4)):
                continue  # a fixed fraction: in coupling
            if c.driver not in self._index or c.driver_default != 0.0 or c.follower_default != 0.0:
                raise ValueError(f"Coupling {c.name!r} of {self.source} is a polynomial of "
                                 f"{c.driver!r} from a nonzero qpos0 or of a coupled joint; a "
                                 f"PolynomialFollower starts at 0 of an independent coordinate.")
            joint = self._scalar[c.follower]
            out.append(PolynomialFollower(c.follower, joint.qpos_index, joint.dof_index,
                                          self._index[c.driver], tuple(c.polycoef)))
        return tuple(out)

    @property
    def load_sites(self) -> tuple[str, ...]:
        """The sites a load is usually put on (a model package's list, else the default load site)."""
        if self.package is not None:
            return self.package.load_sites
        return (self.default_load_site,) if self.default_load_site is not None else ()

    @property
    def muscle_parameters(self) -> Any:
        """The model package's Hill-type parameters of every muscle string (Fmax, optimal fibre
        and tendon slack lengths, pennation, PCSA), or None for a model read from MuJoCo alone."""
        return self.package.muscle_parameters if self.package is not None else None

    @property
    def n_muscles(self) -> int:
        return len(self.muscles)

    def muscle_index(self, name: str) -> int:
        """The index of muscle ``name`` among :attr:`muscle_names`."""
        try:
            return self.muscle_names.index(name)
        except ValueError:
            names = self.muscle_names
            listed = (f"the model has {', '.join(names)}." if len(names) <= MUSCLES_LISTED
                      else unknown_name_hint(name, names, kinds='muscles'))
            raise ValueError(f"Unknown muscle {name!r} in {self.source}; {listed}") from None

    def body_id(self, name: str) -> int:
        """The MuJoCo id of a body, with the nearest names suggested when it does not exist."""
        body = mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_BODY, name)
        if body < 0:
            raise ValueError(f"Unknown body {name!r} in {self.source}; "
                             f"{unknown_name_hint(name, self.body_names, kinds='bodies')}")
        return body

    def replaced(self, *, mj_model: mujoco.MjModel | None = None, package: ModelPackage | None = None) -> Model:
        """The same model with another compiled ``MjModel`` of the same structure, or another
        package record (a Monte Carlo sample's perturbed masses, sites and muscle parameters).

        What was discovered is kept when the new ``MjModel`` has the same joints, ranges,
        ``qpos0``, equalities and actuators (only masses, inertias and positions differ, and no
        muscle takes its force from them); otherwise the model is discovered again.
        """
        new_mj = mj_model if mj_model is not None else self.mj_model
        new_package = package if package is not None else self.package
        if new_mj is not self.mj_model and not self._same_structure(new_mj):
            return Model(new_mj, source=self.source, locked=self.locked, balanced=self.balanced,
                         named=self.named, package=new_package, path=self.path,
                         added_sites=self.added_sites)
        out = copy.copy(self)  # the discovered records and their caches hold for new_mj too
        out.mj_model, out.package = new_mj, new_package
        return out

    def _same_structure(self, other: mujoco.MjModel) -> bool:
        m = self.mj_model
        if (other.njnt, other.nq, other.nv, other.neq, other.nu, other.ntendon) != (
                m.njnt, m.nq, m.nv, m.neq, m.nu, m.ntendon):
            return False
        if any(mu.force_is_automatic for mu in self.muscles):  # F0 = scale / acc0 moves with the masses
            return False
        return all(np.array_equal(getattr(other, a), getattr(m, a)) for a in (
            "jnt_type", "jnt_range", "jnt_limited", "qpos0", "eq_type", "eq_data", "eq_obj1id",
            "eq_obj2id", "eq_active0", "actuator_gainprm", "actuator_biasprm", "actuator_trnid",
            "actuator_lengthrange", "actuator_gear"))


MUSCLES_LISTED = 30  # an unknown muscle's message lists the muscles of a model with this many or fewer
COMPACT_ABOVE = 1e6  # numbers in messages this large are written in exponent notation


def _decimals(value: float, digits: int) -> str:
    """``value`` with ``digits`` decimals, or in six significant digits where fixed point would
    be long (``1.74533e+308``, not a 309-digit number)."""
    return f"{value:.{digits}f}" if abs(value) < COMPACT_ABOVE else f"{value:.6g}"


def real_array(value: object) -> np.ndarray | None:
    """``value`` as a float array if every entry is a real number, else None.

    Bools, strings, None and complex numbers are refused: ``np.array(..., dtype=float)`` would
    turn them into 1.0, a parsed number, NaN or an error from deep inside numpy.
    """
    if isinstance(value, (list, tuple)) and any(isinstance(v, (bool, np.bool_)) for v in value):
        return None  # [0.0, 1.5, True] would become a float array silently
    try:
        array = np.asarray(value)
    except (TypeError, ValueError):  # ragged nesting
        return None
    if array.dtype.kind in "fiu":
        return array.astype(float)
    if array.dtype.kind == "O" and all(isinstance(v, numbers.Real) and not isinstance(
            v, (bool, np.bool_)) for v in array.ravel().tolist()):
        return array.astype(float)
    return None
