"""collisense.Model API: names, argument validation, model errors, big trees."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

cs = pytest.importorskip("collisense")

import urdf_gen  # noqa: E402  (tests dir is put on sys.path by conftest.py)

# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------


def load(path, **kwargs):
    return cs.Model.from_urdf(str(path), **kwargs)


def urdf_joints(path):
    """(name, type) of the top-level <joint> elements (not <transmission><joint>)."""
    root = ET.parse(str(path)).getroot()
    return [(j.get("name"), j.get("type")) for j in root.findall("joint")]


def urdf_links(path):
    return [link.get("name") for link in ET.parse(str(path)).getroot().findall("link")]


def names_argument(message, arg):
    return re.search(rf"(?<![A-Za-z0-9_]){re.escape(arg)}(?![A-Za-z0-9_])", message) is not None


def pin_q(pin, model, x):
    """Our joint-position vector (one value per movable joint, pinocchio order) -> pinocchio q."""
    q = pin.neutral(model)
    for j in model.joints[1:]:
        if j.nq == 1:
            q[j.idx_q] = x[j.idx_v]
        else:  # continuous joints: (cos, sin)
            q[j.idx_q], q[j.idx_q + 1] = np.cos(x[j.idx_v]), np.sin(x[j.idx_v])
    return q


def check(ours, ref, what=""):
    ours = np.asarray(ours, dtype=np.float64)
    ref = np.asarray(ref, dtype=np.float64)
    assert ours.shape == ref.shape, what
    np.testing.assert_allclose(ours, ref, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(ref).max()), err_msg=what)


def assert_rnea_matches_pinocchio(pin, path, n_states=20, seed=0):
    ours = load(path)
    pm = pin.buildModelFromUrdf(str(path))
    pd = pm.createData()
    assert ours.dof == pm.nv
    assert list(ours.joint_names) == list(pm.names)[1:]
    rng = np.random.default_rng(seed)
    for k in range(n_states):
        x = rng.uniform(-np.pi, np.pi, pm.nv)
        for j in pm.joints[1:]:  # respect bounded limits
            lo, hi = pm.lowerPositionLimit[j.idx_q], pm.upperPositionLimit[j.idx_q]
            if j.nq == 1 and np.isfinite(lo) and np.isfinite(hi):
                x[j.idx_v] = rng.uniform(lo, hi)
        qd, qdd = rng.normal(size=pm.nv), rng.normal(size=pm.nv)
        ref = pin.rnea(pm, pd, pin_q(pin, pm, x), qd, qdd)
        check(ours.rnea(x, qd, qdd), ref, f"{path.name} state {k}: rnea")


# ---------------------------------------------------------------------------
# models used by the tests
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def random_urdf_path(tmp_path_factory):
    """A 7-dof random tree (always available, unlike the assets)."""
    return urdf_gen.write_urdf(
        urdf_gen.random_urdf(12345, n_movable=7, name="api_robot"), tmp_path_factory.mktemp("api"), "api_robot.urdf"
    )


@pytest.fixture(scope="module", params=["random", "panda"])
def model(request, random_urdf_path):
    if request.param == "random":
        return load(random_urdf_path)
    return load(request.getfixturevalue("panda_urdf"))


def good_inputs(m, rng=None):
    rng = rng or np.random.default_rng(0)
    n = m.dof
    return {
        "q": rng.uniform(-1, 1, n),
        "qd": rng.normal(size=n),
        "qdd": rng.normal(size=n),
        "tau": rng.normal(size=n),
        "point": np.array([0.01, -0.02, 0.03]),
    }


def some_link(m):
    return list(m.link_names)[-1]


# method -> (argument names, is part of the first API wave)
METHODS = {
    "rnea": (("q", "qd", "qdd"), True),
    "gravity": (("q",), True),
    "mass_matrix": (("q",), True),
    "coriolis_matrix": (("q", "qd"), True),
    "momentum": (("q", "qd"), True),
    "beta": (("q", "qd"), True),
    "aba": (("q", "qd", "tau"), True),
    "jacobian": (("q", "point"), True),
    "coriolis": (("q", "qd"), False),
    "coriolis_transpose_qd": (("q", "qd"), False),
    "kinetic_energy": (("q", "qd"), False),
    "potential_energy": (("q",), False),
    "forward_kinematics": (("q",), False),
}


def call(m, method, inputs):
    if not hasattr(m, method):
        assert not METHODS[method][1], f"collisense.Model.{method} is missing"
        pytest.skip(f"collisense.Model.{method} not implemented yet")
    fn = getattr(m, method)
    if method == "jacobian":
        return fn(inputs["q"], some_link(m), point=inputs["point"])
    return fn(*(inputs[a] for a in METHODS[method][0]))


def _bad_values(n):
    def with_value(v):
        a = np.zeros(n)
        a[n // 2] = v
        return a

    return {
        "short": np.zeros(n - 1),
        "long": np.zeros(n + 1),
        "2d_row": np.zeros((1, n)),
        "2d_col": np.zeros((n, 1)),
        "2d_square": np.zeros((n, n)),
        "scalar": np.float64(0.0),
        "string": "not an array",
        "string_list": ["x"] * n,
        "nan": with_value(np.nan),
        "inf": with_value(np.inf),
        "-inf": with_value(-np.inf),
    }


BAD_KINDS = list(_bad_values(3))
METHOD_ARGS = [(meth, arg) for meth, (args, _) in METHODS.items() for arg in args]


# ---------------------------------------------------------------------------
# names and sizes
# ---------------------------------------------------------------------------


def test_collisense_error_is_exception():
    assert issubclass(cs.CollisenseError, Exception)


def test_panda_names(panda_urdf):
    m = load(panda_urdf)
    movable = [name for name, kind in urdf_joints(panda_urdf) if kind != "fixed"]
    assert m.dof == len(movable)
    assert m.dof >= 7
    names = list(m.joint_names)
    assert len(names) == m.dof
    assert set(names) == set(movable)
    # arm joints 1..7 come first (depth-first order; finger joints hang off the hand)
    assert [nm[-1] for nm in names[:7]] == list("1234567"), names
    assert all("joint" in nm for nm in names[:7]), names
    links = list(m.link_names)
    assert len(links) == len(set(links))
    assert set(links) == set(urdf_links(panda_urdf))


def test_panda_joint_order_matches_pinocchio(panda_urdf, pin):
    m = load(panda_urdf)
    pm = pin.buildModelFromUrdf(str(panda_urdf))
    assert m.dof == pm.nv
    assert list(m.joint_names) == list(pm.names)[1:]


def test_output_shapes_and_dtype(model):
    n = model.dof
    inp = good_inputs(model)
    expected = {
        "rnea": (n,),
        "gravity": (n,),
        "mass_matrix": (n, n),
        "coriolis_matrix": (n, n),
        "momentum": (n,),
        "beta": (n,),
        "aba": (n,),
        "jacobian": (6, n),
    }
    for method, shape in expected.items():
        out = np.asarray(call(model, method, inp))
        assert out.shape == shape, method
        assert out.dtype == np.float64, method
        assert np.all(np.isfinite(out)), method
    m = model.mass_matrix(inp["q"])
    np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-12 * max(1.0, np.abs(m).max()))
    assert np.linalg.eigvalsh(m).min() > 0


def test_jacobian_point_default(model):
    inp = good_inputs(model)
    for link in model.link_names:
        j0 = np.asarray(model.jacobian(inp["q"], link))
        np.testing.assert_array_equal(j0, np.asarray(model.jacobian(inp["q"], link, point=None)))
        np.testing.assert_allclose(j0, np.asarray(model.jacobian(inp["q"], link, point=np.zeros(3))), atol=1e-15)
        # positional point == keyword point
        np.testing.assert_array_equal(
            np.asarray(model.jacobian(inp["q"], link, inp["point"])),
            np.asarray(model.jacobian(inp["q"], link, point=inp["point"])),
        )


def test_calls_are_stateless(model):
    """No stale caches: results depend only on the arguments."""
    rng = np.random.default_rng(5)
    a, b = good_inputs(model, rng), good_inputs(model, rng)
    link = some_link(model)
    first = (model.mass_matrix(a["q"]), model.rnea(a["q"], a["qd"], a["qdd"]), model.jacobian(a["q"], link))
    model.mass_matrix(b["q"])
    model.rnea(b["q"], b["qd"], b["qdd"])
    model.jacobian(b["q"], link)
    model.aba(b["q"], b["qd"], b["tau"])
    again = (model.mass_matrix(a["q"]), model.rnea(a["q"], a["qd"], a["qdd"]), model.jacobian(a["q"], link))
    for x, y in zip(first, again):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def test_inputs_not_modified(model):
    inp = good_inputs(model)
    saved = {k: v.copy() for k, v in inp.items()}
    for method in METHODS:
        if hasattr(model, method):
            call(model, method, inp)
    for k in inp:
        np.testing.assert_array_equal(inp[k], saved[k], err_msg=k)


# ---------------------------------------------------------------------------
# argument validation
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("bad", BAD_KINDS)
@pytest.mark.parametrize("method,arg", METHOD_ARGS, ids=[f"{m}-{a}" for m, a in METHOD_ARGS])
def test_bad_argument_raises_value_error(model, method, arg, bad):
    inp = good_inputs(model)
    inp[arg] = _bad_values(len(inp[arg]))[bad]
    with pytest.raises(ValueError) as info:
        call(model, method, inp)
    assert names_argument(str(info.value), arg), f"message does not name {arg!r}: {info.value}"


def test_unknown_link_raises(model):
    q = good_inputs(model)["q"]
    with pytest.raises((KeyError, ValueError)) as info:
        model.jacobian(q, "no_such_link_xyz")
    assert "no_such_link_xyz" in str(info.value)


def test_joint_name_is_not_a_link(random_urdf_path):
    """Jacobians are per *link*; a joint name is not a valid link name."""
    m = load(random_urdf_path)
    joint = [nm for nm in m.joint_names if nm not in set(m.link_names)][0]
    with pytest.raises((KeyError, ValueError)):
        m.jacobian(np.zeros(m.dof), joint)


def _lenient(fn, reference):
    """Either accepted (and equal to the float64 result) or a clear ValueError/TypeError."""
    try:
        out = fn()
    except (ValueError, TypeError) as exc:
        assert str(exc).strip(), "error without a message"
        return
    check(out, reference)


def test_float32_input_does_not_crash(model):
    inp = good_inputs(model)
    f32 = {k: v.astype(np.float32) for k, v in inp.items()}
    up = {k: v.astype(np.float64) for k, v in f32.items()}  # exact upcast
    link = some_link(model)
    _lenient(lambda: model.rnea(f32["q"], f32["qd"], f32["qdd"]), model.rnea(up["q"], up["qd"], up["qdd"]))
    _lenient(lambda: model.mass_matrix(f32["q"]), model.mass_matrix(up["q"]))
    _lenient(lambda: model.aba(f32["q"], f32["qd"], f32["tau"]), model.aba(up["q"], up["qd"], up["tau"]))
    _lenient(
        lambda: model.jacobian(f32["q"], link, point=f32["point"]), model.jacobian(up["q"], link, point=up["point"])
    )


def test_list_and_strided_input_does_not_crash(model):
    inp = good_inputs(model)
    n = model.dof
    ref = model.rnea(inp["q"], inp["qd"], inp["qdd"])
    _lenient(lambda: model.rnea(list(inp["q"]), list(inp["qd"]), list(inp["qdd"])), ref)
    strided = np.zeros(2 * n)
    strided[::2] = inp["q"]
    _lenient(lambda: model.rnea(strided[::2], inp["qd"], inp["qdd"]), ref)
    _lenient(lambda: model.rnea(inp["q"][::-1][::-1], inp["qd"], inp["qdd"]), ref)
    ints = np.zeros(n, dtype=np.int64)
    _lenient(lambda: model.gravity(ints), model.gravity(np.zeros(n)))


def _unaligned(a):
    """`a` copied into float64 memory that starts one byte off an 8-byte boundary (a buffer
    at an odd offset, a memory map): C-contiguous, but not aligned."""
    b = np.frombuffer(bytearray(a.nbytes + 1), np.float64, offset=1, count=a.size).reshape(a.shape)
    b[...] = a
    assert not b.flags.aligned
    return b


def _packed_field(a):
    """`a` as the field of a packed record array (strides of 9 or 57 bytes, not whole floats)."""
    rec = np.zeros(a.shape[0], dtype=[("flag", "i1"), ("x", "f8", a.shape[1:])])
    rec["x"] = a
    assert rec["x"].strides[0] % 8 != 0
    return rec["x"]


def test_unaligned_and_packed_arrays_give_the_same_numbers(model):
    """Such arrays used to be read with the wrong strides (wrong numbers, no error) or to panic
    inside a batch, after which every call on the model failed (its workspace poisoned)."""
    inp = good_inputs(model)
    n = model.dof
    ref = model.gravity(inp["q"])
    np.testing.assert_array_equal(model.gravity(_unaligned(inp["q"])), ref)
    np.testing.assert_array_equal(model.gravity(_packed_field(inp["q"][None, :])[0]), ref)
    rng = np.random.default_rng(3)
    T = 20
    q = inp["q"] + 0.01 * rng.normal(size=(T, n))
    qd, tau = rng.normal(size=(T, n)), rng.normal(size=(T, n))
    t = np.arange(T) * 2e-3
    want = cs.MomentumObserver(model, 10.0, 1e-3).run(q, qd, tau, t=t)
    for got in (
        cs.MomentumObserver(model, 10.0, 1e-3).run(_unaligned(q), qd, tau, t=_unaligned(t)),
        cs.MomentumObserver(model, 10.0, 1e-3).run(_packed_field(q), qd, _packed_field(tau), t=t),
    ):
        np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(model.gravity(inp["q"]), ref)


# ---------------------------------------------------------------------------
# model errors
# ---------------------------------------------------------------------------

INERTIAL = (
    '<inertial><origin xyz="0 0 0.1"/><mass value="{mass}"/>'
    '<inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="0" ixz="0" iyz="0"/></inertial>'
)


def link_xml(name, mass=1.0, inertia=(0.01, 0.01, 0.01), inertial=True):
    body = INERTIAL.format(mass=mass, ixx=inertia[0], iyy=inertia[1], izz=inertia[2]) if inertial else ""
    return f'<link name="{name}">{body}</link>'


def joint_xml(name, parent, child, kind="revolute", axis="0 0 1"):
    axis_el = f'<axis xyz="{axis}"/>' if axis is not None and kind != "fixed" else ""
    limit = '<limit lower="-1" upper="1" effort="10" velocity="1"/>' if kind in ("revolute", "prismatic") else ""
    return (
        f'<joint name="{name}" type="{kind}"><origin xyz="0 0 0.2" rpy="0 0 0"/>'
        f'<parent link="{parent}"/><child link="{child}"/>{axis_el}{limit}</joint>'
    )


def robot_xml(*elements):
    return '<?xml version="1.0"?>\n<robot name="bad">\n' + "\n".join(elements) + "\n</robot>\n"


def minimal(**override):
    """base --j1(revolute)--> l1 --j2(revolute)--> l2 ; each piece overridable."""
    parts = {
        "base": link_xml("base", inertial=False),
        "l1": link_xml("l1"),
        "l2": link_xml("l2"),
        "j1": joint_xml("j1", "base", "l1"),
        "j2": joint_xml("j2", "l1", "l2", axis="1 0 0"),
    }
    parts.update(override)
    return robot_xml(*[v for v in parts.values() if v])


def expect_model_error(tmp_path, text, *names, filename="bad.urdf"):
    path = urdf_gen.write_urdf(text, tmp_path, filename)
    with pytest.raises(cs.CollisenseError) as info:
        load(path)
    msg = str(info.value)
    assert msg.strip(), "empty error message"
    if names:
        assert any(nm in msg for nm in names), f"message should name one of {names}: {msg!r}"
    return msg


def test_minimal_good_urdf_loads(tmp_path):
    m = load(urdf_gen.write_urdf(minimal(), tmp_path))
    assert m.dof == 2
    assert list(m.joint_names) == ["j1", "j2"]
    assert set(m.link_names) == {"base", "l1", "l2"}


def test_missing_file(tmp_path):
    path = tmp_path / "does_not_exist.urdf"
    with pytest.raises(cs.CollisenseError) as info:
        load(path)
    assert "does_not_exist" in str(info.value)


@pytest.mark.parametrize(
    "text",
    [
        "",
        "this is not xml",
        '<robot name="x"><link name="a">',
        '<robot name="x"><link name="a"></robot>',
        "<notrobot/>",
    ],
    ids=["empty", "text", "unclosed", "mismatched", "no-robot"],
)
def test_malformed_urdf(tmp_path, text):
    expect_model_error(tmp_path, text)


def test_missing_inertial_on_movable_leaf(tmp_path):
    expect_model_error(tmp_path, minimal(l2=link_xml("leaf_no_inertial", inertial=False),
                                         j2=joint_xml("j2", "l1", "leaf_no_inertial")), "leaf_no_inertial")


def test_negative_mass(tmp_path):
    expect_model_error(
        tmp_path, minimal(l1=link_xml("neg_mass_link", mass=-1.0), j1=joint_xml("j1", "base", "neg_mass_link"),
                          j2=joint_xml("j2", "neg_mass_link", "l2")), "neg_mass_link")


def test_inertia_violates_triangle_inequality(tmp_path):
    expect_model_error(
        tmp_path,
        minimal(l2=link_xml("bad_inertia_link", inertia=(0.01, 0.01, 0.05)), j2=joint_xml("j2", "l1", "bad_inertia_link")),
        "bad_inertia_link",
    )


def test_negative_principal_inertia(tmp_path):
    expect_model_error(
        tmp_path,
        minimal(l2=link_xml("neg_inertia_link", inertia=(-0.01, 0.01, 0.01)), j2=joint_xml("j2", "l1", "neg_inertia_link")),
        "neg_inertia_link",
    )


def test_unknown_joint_type(tmp_path):
    expect_model_error(tmp_path, minimal(j2=joint_xml("weird_joint", "l1", "l2", kind="banana")), "weird_joint", "banana")


def test_zero_axis(tmp_path):
    expect_model_error(tmp_path, minimal(j2=joint_xml("zero_axis_joint", "l1", "l2", axis="0 0 0")), "zero_axis_joint")


def test_two_roots(tmp_path):
    text = minimal(extra_root=link_xml("second_root"), extra_child=link_xml("orphan_child"),
                   extra_joint=joint_xml("j3", "second_root", "orphan_child"))
    expect_model_error(tmp_path, text, "second_root", "base")


def test_link_with_two_parents(tmp_path):
    # l1 -> l2 and base -> l2: a closed loop through l2
    text = minimal(j3=joint_xml("loop_joint", "base", "l2"))
    expect_model_error(tmp_path, text, "l2", "loop_joint")


def test_cycle_without_root(tmp_path):
    text = robot_xml(
        link_xml("cyc_a"), link_xml("cyc_b"), link_xml("cyc_c"),
        joint_xml("ja", "cyc_a", "cyc_b"), joint_xml("jb", "cyc_b", "cyc_c"), joint_xml("jc", "cyc_c", "cyc_a"),
    )
    msg = expect_model_error(tmp_path, text)
    assert any(w in msg.lower() for w in ("cyc_a", "cyc_b", "cyc_c", "loop", "cycle", "root")), msg


def test_joint_references_undefined_link(tmp_path):
    expect_model_error(tmp_path, minimal(j2=joint_xml("j2", "l1", "ghost_link"), l2=""), "ghost_link")


def test_duplicate_link_name(tmp_path):
    expect_model_error(tmp_path, minimal(dup=link_xml("l1")), "l1")


def test_more_than_64_movable_joints(tmp_path):
    text = urdf_gen.random_urdf(65, n_movable=65, n_fixed=3)
    assert urdf_gen.movable_joint_count(text) == 65
    msg = expect_model_error(tmp_path, text)
    assert "64" in msg or "65" in msg, msg


def test_64_movable_joints_load(tmp_path, pin):
    path = urdf_gen.write_urdf(urdf_gen.random_urdf(64, n_movable=64, n_fixed=3), tmp_path, "r64.urdf")
    assert_rnea_matches_pinocchio(pin, path, n_states=5)


# ---------------------------------------------------------------------------
# big trees
# ---------------------------------------------------------------------------


def test_humanoid_60_joints(tmp_path, pin):
    text = urdf_gen.humanoid_urdf(7, n_movable=60)
    assert urdf_gen.movable_joint_count(text) == 60
    path = urdf_gen.write_urdf(text, tmp_path, "humanoid60.urdf")
    m = load(path)
    assert m.dof == 60
    assert set(m.link_names) == set(urdf_gen.link_names(text))
    assert_rnea_matches_pinocchio(pin, path, n_states=20)
