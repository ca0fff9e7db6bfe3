"""The Robot handle: bundled robots, properties, TOML descriptions, errors, pickling, the GIL."""

import pathlib
import pickle
import threading
import time

import numpy as np
import pytest

import cdpr

ANCHORS = np.array([[0.590, -0.670], [0.670, 0.850], [-0.590, 0.430], [-0.940, -0.580]])


def test_bundled_robots_are_the_seed_paper_s(robot, literal):
    assert repr(robot) == "Robot(name='seed', pattern='planar-pose', cables=4)"
    assert (robot.dof, robot.cable_count, robot.redundancy, robot.pattern) == (3, 4, 1, "planar-pose")
    for r in (robot, literal):
        assert r.anchors.shape == (4, 3) and np.array_equal(r.anchors[:, :2], ANCHORS)
        assert np.array_equal(r.f_min, [1.0] * 4) and np.array_equal(r.f_max, [20.0] * 4)
        assert np.array_equal(r.length_min, [0.25] * 4) and np.array_equal(r.length_max, [1.85] * 4)
        assert np.array_equal(r.axial_stiffness, [1e4] * 4)
    assert np.array_equal(robot.attachments[:, :2], [[0.05, 0.05], [0.05, -0.05], [-0.05, -0.05], [-0.05, 0.05]])
    assert np.array_equal(literal.attachments[:, :2], [[0.05, -0.05], [0.05, 0.05], [-0.05, 0.05], [-0.05, -0.05]])
    assert np.array_equal(robot.frame_min[:2], [-0.94, -0.67]) and np.array_equal(robot.frame_max[:2], [0.67, 0.85])
    assert robot.characteristic_length == pytest.approx(0.05 * np.sqrt(2))
    assert robot == cdpr.Robot.seed() and robot != literal and robot != "seed"


def test_toml_round_trip_as_text_and_as_file(robot, tmp_path, circle):
    text = robot.to_toml()
    assert 'pattern = "planar-pose"' in text and "[defaults]" in text
    from_text = cdpr.Robot.from_toml(text)
    path = tmp_path / "seed.toml"
    path.write_text(text)
    for r in [from_text, cdpr.Robot.from_toml(path), cdpr.Robot.from_toml(str(path))]:
        assert r.name == "seed"
        # The file is in mm: 1e-9 mm of rounding is at most 1e-12 m.
        assert np.abs(r.inverse_kinematics(circle) - robot.inverse_kinematics(circle)).max() < 1e-12


def test_pickle_goes_through_the_description(literal, circle):
    back = pickle.loads(pickle.dumps(literal))
    assert back.name == "seed-literal"
    assert np.abs(back.inverse_kinematics(circle) - literal.inverse_kinematics(circle)).max() < 1e-12


def test_every_supported_type_loads_and_the_rest_is_refused_with_the_reason(robot, tmp_path):
    # The seed's geometry read as a planar point robot is a supported type (2 dof, 4 cables).
    point = cdpr.Robot.from_toml(robot.to_toml().replace("planar-pose", "planar-point"))
    assert (point.pattern, point.dof, point.cable_count, point.redundancy) == ("planar-point", 2, 4, 2)
    assert point.inverse_kinematics(np.zeros(2)).shape == (4,)
    # Three cables hold a planar pose only where gravity pulls against them.
    three = robot.to_toml()
    three = three[: three.rindex("[[cable]]")]
    path = tmp_path / "three.toml"
    path.write_text(three)
    with pytest.raises(
        cdpr.DescriptionError,
        match=r"three\.toml: pattern: 3 cables cannot hold a planar-pose platform \(3 degrees of freedom\) "
        r"without gravity: give \[platform\] gravity_m_s2",
    ):
        cdpr.Robot.from_toml(path)
    nine = robot.to_toml() + "\n".join(["[[cable]]", 'anchor_mm = [0.0, 700.0]', "attachment_mm = [0.0, 50.0]"] * 5)
    with pytest.raises(cdpr.DescriptionError, match=r"planar-pose with 9 cables is not supported: .* 3 to 8 cables"):
        cdpr.Robot.from_toml(nine)


def test_invalid_descriptions_keep_the_core_messages(robot, tmp_path):
    bad = robot.to_toml().replace("[[cable]]", "[[cable]]\nf_min_n = 5.0\nf_max_n = 2.0", 1)
    with pytest.raises(cdpr.ModelError, match=r"^cable 1: f_min 5 N is not below f_max 2 N$"):
        cdpr.Robot.from_toml(bad)
    path = tmp_path / "bad.toml"
    path.write_text(bad)
    with pytest.raises(cdpr.DescriptionError, match=r"bad\.toml: cable 1: f_min 5 N is not below f_max 2 N$"):
        cdpr.Robot.from_toml(pathlib.Path(path))
    with pytest.raises(cdpr.DescriptionError, match="stiffness_n"):
        cdpr.Robot.from_toml(robot.to_toml().replace("ea_n =", "stiffness_n = 1.0\nea_n ="))
    with pytest.raises(cdpr.DescriptionError, match=r"cable 1: ea_n is missing"):
        cdpr.Robot.from_toml(robot.to_toml().replace("ea_n = 10000.0\n", ""))
    with pytest.raises(cdpr.DescriptionError, match="absent.toml"):
        cdpr.Robot.from_toml(tmp_path / "absent.toml")
    with pytest.raises(cdpr.InputError, match="from_toml takes a path or TOML text, got int"):
        cdpr.Robot.from_toml(3)


def test_exception_classes_form_one_tree():
    assert issubclass(cdpr.CdprError, ValueError)
    for cls in (cdpr.ModelError, cdpr.InputError, cdpr.SingularError):
        assert issubclass(cls, cdpr.CdprError)
    assert issubclass(cdpr.DescriptionError, cdpr.ModelError)
    assert cdpr.InputError.__module__ == "cdpr"


def test_long_calls_release_the_gil(robot):
    # While a Python thread counts, a long native call must let it run: with the GIL held the
    # counter would stand still for the whole call.
    rng = np.random.default_rng(0)
    n = 3000
    poses = np.column_stack([rng.uniform(-0.5, 0.3, n), rng.uniform(-0.3, 0.5, n), np.zeros(n)])
    count = [0]
    done = threading.Event()

    def counter():
        while not done.is_set():
            count[0] += 1

    t = threading.Thread(target=counter)
    t.start()
    time.sleep(0.05)
    try:
        before = count[0]
        start = time.perf_counter()
        r = robot.tensions(poses, method="qp")  # about 30 us per pose: tens of milliseconds
        elapsed = time.perf_counter() - start
        during = count[0] - before
    finally:
        done.set()
        t.join()
    assert r.tensions.shape == (n, 4)
    assert elapsed > 0.01 and during > 1000, (elapsed, during)


def test_threads_give_the_same_answers_as_one_call(robot):
    rng = np.random.default_rng(2)
    poses = np.column_stack([rng.uniform(-0.5, 0.3, 40_000), rng.uniform(-0.3, 0.5, 40_000), rng.uniform(-0.2, 0.2, 40_000)])
    whole = robot.tensions(poses).tensions
    parts = np.concatenate([robot.tensions(p).tensions for p in np.array_split(poses, 7)])
    assert np.array_equal(whole, parts)
    results = [None, None]

    def work(i):
        results[i] = robot.inverse_kinematics(poses)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert np.array_equal(results[0], results[1])
