"""Differential tests: collisense rigid-body dynamics vs Pinocchio.

Models: every URDF in assets/robots (discovered by glob at collection time)
plus 20 random trees from ``urdf_gen`` (seeds 0..19) and 5 whose links are, one in
two, point masses (seeds 100..104).  For each model, 100
random states (q within limits for bounded joints, else uniform in
[-pi, pi]; qd, qdd, tau ~ N(0, 1)) are compared quantity by quantity with

    np.testing.assert_allclose(ours, ref, rtol=1e-9,
                               atol=1e-9 * max(1.0, np.abs(ref).max()))

Pinocchio conventions used for the references (pinocchio 4.1):

* joint order: ``model.names[1:]`` (urdfdom/pinocchio visit each link's child
  joints sorted by joint name, byte-wise, depth-first pre-order; fixed joints
  become frames, their child bodies are merged into the parent body);
* continuous joints have nq = 2 (cos, sin) and nv = 1; all other supported
  joints have nq = nv = 1.  ``idx_q`` / ``idx_v`` are used for the mapping;
* ``crba`` is symmetrized from its upper triangle (the C++ algorithm only
  fills the upper triangle; the 4.1 Python binding happens to return it
  symmetric, but we do not rely on that);
* link Jacobians: the BODY frame named after the URDF link,
  ``getFrameJacobian(..., ReferenceFrame.LOCAL_WORLD_ALIGNED)`` after
  ``computeJointJacobians`` + ``updateFramePlacements``; rows are
  [linear; angular].  At a point p given in the link frame:
  J_lin(p) = J_lin - skew(R p) J_ang, J_ang unchanged.

Our joint order is mapped onto pinocchio's by joint name, so a wrong order
fails ``test_joint_names`` without making every numeric test meaningless.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zlib
from pathlib import Path

import numpy as np
import pytest

cs = pytest.importorskip("collisense")
pin = pytest.importorskip("pinocchio")

import urdf_gen  # noqa: E402  (tests dir is put on sys.path by conftest.py)

ASSETS = Path(__file__).resolve().parents[2] / "assets" / "robots"
N_STATES = 100
RANDOM_SEEDS = range(20)
POINT_MASS_SEEDS = range(100, 105)
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def check(ours, ref, what):
    ours = np.asarray(ours, dtype=np.float64)
    ref = np.asarray(ref, dtype=np.float64)
    assert ours.shape == ref.shape, f"{what}: shape {ours.shape}, expected {ref.shape}"
    np.testing.assert_allclose(ours, ref, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(ref).max()), err_msg=what)


def skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def urdf_link_names(path):
    return [link.get("name") for link in ET.parse(str(path)).getroot().findall("link")]


def _model_specs():
    specs = [pytest.param(("asset", p), id=f"asset-{p.stem}") for p in sorted(ASSETS.glob("*.urdf"))]
    specs += [pytest.param(("random", s), id=f"random-{s:02d}") for s in RANDOM_SEEDS]
    specs += [pytest.param(("point-mass", s), id=f"point-mass-{s:02d}") for s in POINT_MASS_SEEDS]
    return specs


def point_mass_urdf(seed):
    """A random tree whose links are, one in two, point masses (zero inertia about their
    centre of mass, which stays off the origin): physical, accepted by Pinocchio and by us."""
    root = ET.fromstring(urdf_gen.random_urdf(seed))
    rng = np.random.default_rng(seed)
    for inertia in root.iter("inertia"):
        if rng.random() < 0.5:
            for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
                inertia.set(k, "0")
    return ET.tostring(root, encoding="unicode")


class Case:
    """One model: our Model, the pinocchio Model, random states and references."""

    def __init__(self, label, path, seed):
        self.label = label
        self.path = Path(path)
        self.pm = pin.buildModelFromUrdf(str(path))
        self.pd = self.pm.createData()
        self.ours = cs.Model.from_urdf(str(path))
        self.pin_names = list(self.pm.names)[1:]
        self.links = urdf_link_names(path)

        for name, j in zip(self.pin_names, self.pm.joints[1:]):
            assert j.nv == 1 and j.nq in (1, 2), f"{label}: unsupported pinocchio joint {name} ({j.shortname()})"

        our_names = list(self.ours.joint_names)
        self.perm = None
        if sorted(our_names) == sorted(self.pin_names) and len(set(our_names)) == len(our_names):
            # ours[i] corresponds to pinocchio velocity index perm[i]
            idx_v = {n: j.idx_v for n, j in zip(self.pin_names, self.pm.joints[1:])}
            self.perm = np.array([idx_v[n] for n in our_names], dtype=int)

        self.frame_ids = {}
        for link in self.links:
            assert self.pm.existFrame(link, pin.FrameType.BODY), f"{label}: no BODY frame for link {link}"
            self.frame_ids[link] = self.pm.getFrameId(link, pin.FrameType.BODY)

        rng = np.random.default_rng(seed)
        self.states = [self._reference(rng) for _ in range(N_STATES)]

    # -- state generation and pinocchio references -------------------------
    def _random_positions(self, rng):
        """Joint positions (angle / displacement), pinocchio velocity order."""
        pm = self.pm
        x = np.empty(pm.nv)
        for j in pm.joints[1:]:
            lo, hi = pm.lowerPositionLimit[j.idx_q], pm.upperPositionLimit[j.idx_q]
            if j.nq == 1 and np.isfinite(lo) and np.isfinite(hi) and lo <= hi and hi - lo < 1e6:
                x[j.idx_v] = rng.uniform(lo, hi)
            else:
                x[j.idx_v] = rng.uniform(-np.pi, np.pi)
        return x

    def to_pin_q(self, x):
        q = pin.neutral(self.pm)
        for j in self.pm.joints[1:]:
            a = x[j.idx_v]
            if j.nq == 1:
                q[j.idx_q] = a
            else:  # continuous: (cos, sin)
                q[j.idx_q] = np.cos(a)
                q[j.idx_q + 1] = np.sin(a)
        return q

    def _reference(self, rng):
        pm, pd = self.pm, self.pd
        n = pm.nv
        x = self._random_positions(rng)
        qd, qdd, tau = rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
        points = {link: rng.normal(scale=0.3, size=3) for link in self.links}
        q = self.to_pin_q(x)

        ref = {"x": x, "qd": qd, "qdd": qdd, "tau": tau, "points": points}
        mm = pin.crba(pm, pd, q).copy()
        ref["M"] = np.triu(mm) + np.triu(mm, 1).T
        ref["g"] = pin.computeGeneralizedGravity(pm, pd, q).copy()
        ref["C"] = pin.computeCoriolisMatrix(pm, pd, q, qd).copy()
        ref["rnea"] = pin.rnea(pm, pd, q, qd, qdd).copy()
        ref["aba"] = pin.aba(pm, pd, q, qd, tau).copy()
        ref["ke"] = float(pin.computeKineticEnergy(pm, pd, q, qd))
        ref["pe"] = float(pin.computePotentialEnergy(pm, pd, q))
        pin.computeJointJacobians(pm, pd, q)
        pin.updateFramePlacements(pm, pd)
        jac, jac_pt, poses = {}, {}, {}
        for link, fid in self.frame_ids.items():
            j = pin.getFrameJacobian(pm, pd, fid, LWA).copy()
            oMf = pd.oMf[fid]
            jp = j.copy()
            jp[:3] -= skew(oMf.rotation @ points[link]) @ j[3:]
            jac[link], jac_pt[link] = j, jp
            poses[link] = oMf.homogeneous.copy()
        ref["J"], ref["Jp"], ref["poses"] = jac, jac_pt, poses
        return ref

    # -- mapping to our joint order -----------------------------------------
    def require_perm(self):
        if self.perm is None:
            pytest.fail(
                f"{self.label}: joint names differ from pinocchio's; ours={list(self.ours.joint_names)}, "
                f"pinocchio={self.pin_names}"
            )
        return self.perm

    def vec(self, v):
        return np.asarray(v)[self.perm]

    def mat(self, a):
        return np.asarray(a)[np.ix_(self.perm, self.perm)]

    def cols(self, a):
        return np.asarray(a)[:, self.perm]

    def iter_states(self):
        """Yields (index, q, qd, qdd, tau, ref) with q/qd/qdd/tau in OUR joint order."""
        self.require_perm()
        for k, ref in enumerate(self.states):
            yield k, self.vec(ref["x"]), self.vec(ref["qd"]), self.vec(ref["qdd"]), self.vec(ref["tau"]), ref


@pytest.fixture(scope="module", params=_model_specs())
def case(request, tmp_path_factory):
    kind, what = request.param
    if kind == "asset":
        path, label = what, f"asset-{what.stem}"
        seed = zlib.crc32(path.stem.encode())
    elif kind == "random":
        path, label = urdf_gen.write_random_urdf(tmp_path_factory.mktemp(f"random{what}"), what), f"random-{what:02d}"
        seed = 1000 + what
    else:
        text = point_mass_urdf(what)
        path = urdf_gen.write_urdf(text, tmp_path_factory.mktemp(f"pointmass{what}"))
        label, seed = f"point-mass-{what:02d}", 2000 + what
    return Case(label, path, seed)


def require(model, attr):
    if not hasattr(model, attr):
        pytest.skip(f"collisense.Model.{attr} not implemented yet")
    return getattr(model, attr)


# ---------------------------------------------------------------------------
# structure
# ---------------------------------------------------------------------------


def test_dof(case):
    assert case.ours.dof == case.pm.nv


def test_joint_names(case):
    assert list(case.ours.joint_names) == case.pin_names


def test_link_names(case):
    ours = list(case.ours.link_names)
    assert len(ours) == len(set(ours)), "duplicate link names"
    assert set(ours) == set(case.links)


# ---------------------------------------------------------------------------
# dynamics
# ---------------------------------------------------------------------------


def test_mass_matrix(case):
    m = case.ours
    for k, q, qd, qdd, tau, ref in case.iter_states():
        ours = np.asarray(m.mass_matrix(q))
        check(ours, case.mat(ref["M"]), f"{case.label} state {k}: M")
        check(ours.T, ours, f"{case.label} state {k}: M symmetric")


def test_gravity(case):
    m = case.ours
    for k, q, qd, qdd, tau, ref in case.iter_states():
        check(m.gravity(q), case.vec(ref["g"]), f"{case.label} state {k}: g")


def test_coriolis_matrix(case):
    m = case.ours
    for k, q, qd, qdd, tau, ref in case.iter_states():
        check(m.coriolis_matrix(q, qd), case.mat(ref["C"]), f"{case.label} state {k}: C")


def test_momentum(case):
    m = case.ours
    for k, q, qd, qdd, tau, ref in case.iter_states():
        p = case.vec(ref["M"] @ ref["qd"])
        check(m.momentum(q, qd), p, f"{case.label} state {k}: p = M qd")


def test_beta(case):
    m = case.ours
    for k, q, qd, qdd, tau, ref in case.iter_states():
        beta = case.vec(ref["g"] - ref["C"].T @ ref["qd"])
        check(m.beta(q, qd), beta, f"{case.label} state {k}: beta = g - C^T qd")


def test_rnea(case):
    m = case.ours
    for k, q, qd, qdd, tau, ref in case.iter_states():
        check(m.rnea(q, qd, qdd), case.vec(ref["rnea"]), f"{case.label} state {k}: rnea")


def test_aba(case):
    m = case.ours
    for k, q, qd, qdd, tau, ref in case.iter_states():
        check(m.aba(q, qd, tau), case.vec(ref["aba"]), f"{case.label} state {k}: aba")


def test_jacobian_at_origin(case):
    m = case.ours
    for k, q, qd, qdd, tau, ref in case.iter_states():
        for link in case.links:
            check(m.jacobian(q, link), case.cols(ref["J"][link]), f"{case.label} state {k}: J({link})")


def test_jacobian_at_point(case):
    m = case.ours
    for k, q, qd, qdd, tau, ref in case.iter_states():
        for link in case.links:
            point = ref["points"][link]
            check(
                m.jacobian(q, link, point=point),
                case.cols(ref["Jp"][link]),
                f"{case.label} state {k}: J({link}, point={point.tolist()})",
            )


# ---------------------------------------------------------------------------
# planned API (skips while not implemented)
# ---------------------------------------------------------------------------


def test_coriolis_times_qd(case):
    fn = require(case.ours, "coriolis")
    for k, q, qd, qdd, tau, ref in case.iter_states():
        check(fn(q, qd), case.vec(ref["C"] @ ref["qd"]), f"{case.label} state {k}: C qd")


def test_coriolis_transpose_qd(case):
    fn = require(case.ours, "coriolis_transpose_qd")
    for k, q, qd, qdd, tau, ref in case.iter_states():
        check(fn(q, qd), case.vec(ref["C"].T @ ref["qd"]), f"{case.label} state {k}: C^T qd")


def test_kinetic_energy(case):
    fn = require(case.ours, "kinetic_energy")
    for k, q, qd, qdd, tau, ref in case.iter_states():
        check(fn(q, qd), ref["ke"], f"{case.label} state {k}: kinetic energy")


def test_potential_energy(case):
    fn = require(case.ours, "potential_energy")
    for k, q, qd, qdd, tau, ref in case.iter_states():
        check(fn(q), ref["pe"], f"{case.label} state {k}: potential energy")


def test_forward_kinematics(case):
    fn = require(case.ours, "forward_kinematics")
    link_order = list(case.ours.link_names)
    for k, q, qd, qdd, tau, ref in case.iter_states():
        out = fn(q)
        if isinstance(out, dict):
            assert set(out) == set(case.links), f"{case.label}: forward_kinematics keys"
            poses = out
        else:
            assert len(out) == len(link_order), f"{case.label}: forward_kinematics length"
            poses = dict(zip(link_order, out))
        for link in case.links:
            check(poses[link], ref["poses"][link], f"{case.label} state {k}: pose({link})")
