"""Calibration formats, load_rig sniffing, bad input, the calib CLI, and real-data acceptance."""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

from swarmcap.camera import CalibrationError, Camera, Rig
from swarmcap.errors import InputError
from swarmcap.io.calib_formats import (
    read_bouguet,
    read_bouguet_folder,
    read_easymocap,
    read_qca,
    write_easymocap,
)
from swarmcap.io.calibration import (
    CalibrationWarning,
    check_image_size,
    detect_format,
    distortion_problem,
    load_rig,
    read_toml,
    write_toml,
)
from swarmcap.io.openpose import BODY25B as _BODY25B
from swarmcap.io.openpose import read_openpose_json

GOLDEN = Path(__file__).resolve().parent / "data" / "calib"
SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"
P2S = SHARED / "pose2sim_demo"
PARSEC = SHARED / "parsec-bodytrack" / "sequenceB_2"


def _need(path: Path) -> Path:
    if not path.exists():
        pytest.skip(f"shared data not available: {path}")
    return path


# ----------------------------------------------------------------------------- reference rig
def _look_at(C: np.ndarray, target: np.ndarray) -> np.ndarray:
    z = target - C
    z = z / np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z])


def reference_rig() -> Rig:
    """The rig every golden file in tests/data/calib describes (built here from geometry)."""
    target = np.array([0.0, 0.0, 1.0])
    cams = []
    for name, C, size, K, dist in (
        ("camA", np.array([3.0, 0.0, 1.5]), (640, 480),
         [[800.0, 0, 319.5], [0, 801.0, 239.5], [0, 0, 1]], [-0.1, 0.01, 0.001, -0.0005, 0]),
        ("camB", np.array([0.0, -4.0, 2.0]), (800, 600),
         [[1000.0, 0, 399.5], [0, 1000.0, 299.5], [0, 0, 1]], [-0.2, 0.05, 0, 0, 0.001]),
    ):
        R = _look_at(C, target)
        cams.append(Camera(name, size, np.array(K), np.array(dist), R, -R @ C))
    return Rig(tuple(cams))


def random_rig(rng: np.random.Generator, n: int = 3) -> Rig:
    cams = []
    for i in range(n):
        C = rng.uniform(-5, 5, 3) + [0, 0, 3]
        R = _look_at(C, rng.uniform(-0.5, 0.5, 3))
        f = rng.uniform(500, 2000)
        K = np.array([[f, 0, rng.uniform(300, 700)], [0, f * rng.uniform(0.99, 1.01),
                                                        rng.uniform(200, 500)], [0, 0, 1]])
        cam = Camera(f"cam{i}", (int(rng.integers(640, 2000)), int(rng.integers(480, 2000))),
                     K, rng.normal(0, 0.05, 5), R, -R @ C)
        while distortion_problem(cam) is not None:  # a lens that is plausible over the image
            cam = Camera(cam.name, cam.size, cam.K, cam.dist * 0.5, cam.R, cam.t)
        cams.append(cam)
    return Rig(tuple(cams))


def assert_same_rig(a: Rig, b: Rig, tol: float = 1e-9, names: bool = True) -> None:
    assert len(a) == len(b)
    for ca, cb in zip(a, b, strict=True):
        if names:
            assert ca.name == cb.name
        assert ca.size == cb.size, ca.name
        np.testing.assert_allclose(ca.K, cb.K, atol=tol, rtol=0)
        np.testing.assert_allclose(ca.dist, cb.dist, atol=tol, rtol=0)
        np.testing.assert_allclose(ca.R, cb.R, atol=tol, rtol=0)
        np.testing.assert_allclose(ca.t, cb.t, atol=tol, rtol=0)


def assert_exact_roundtrip(a: Rig, b: Rig) -> None:
    assert a.names == b.names
    for ca, cb in zip(a, b, strict=True):
        assert ca.size == cb.size
        assert np.array_equal(ca.K, cb.K)
        assert np.array_equal(ca.dist, cb.dist)
        assert np.array_equal(ca.t, cb.t)
        assert np.abs(ca.R - cb.R).max() <= 1e-12


# ----------------------------------------------------------------------------- golden files
@pytest.mark.parametrize("rel", ["Calib.toml", "intri.yml", "extri.yml", ".", "rig.qca.txt",
                                 "bouguet", "bouguet/camA.cal"])
def test_golden_files_describe_the_reference_rig(rel: str) -> None:
    rig = load_rig(GOLDEN / rel)
    ref = reference_rig()
    if rel == "bouguet/camA.cal":
        ref = ref.subset(["camA"])
    if rel.startswith("bouguet"):  # .cal has no size: default 640x480 for every camera
        ref = Rig(tuple(Camera(c.name, (640, 480), c.K, c.dist, c.R, c.t) for c in ref))
    assert_same_rig(rig, ref, tol=1e-9)


def test_detect_format_by_extension_and_content(tmp_path: Path) -> None:
    assert detect_format(GOLDEN / "Calib.toml") == "toml"
    assert detect_format(GOLDEN / "intri.yml") == "easymocap"
    assert detect_format(GOLDEN) == "easymocap"
    assert detect_format(GOLDEN / "rig.qca.txt") == "qualisys"
    assert detect_format(GOLDEN / "bouguet") == "bouguet"
    xml = tmp_path / "export.txt"  # Qualisys content under a plain .txt name
    shutil.copy(GOLDEN / "rig.qca.txt", xml)
    assert detect_format(xml) == "qualisys"
    with pytest.raises(CalibrationError, match="unknown calibration format"):
        detect_format(tmp_path)


def test_swarmcap_load_rig_still_works() -> None:
    import swarmcap

    assert swarmcap.load_rig(GOLDEN / "Calib.toml").names == ["camA", "camB"]


# ----------------------------------------------------------------------------- round trips
def test_toml_roundtrip_exact(tmp_path: Path) -> None:
    for rig in (reference_rig(), random_rig(np.random.default_rng(1))):
        write_toml(rig, tmp_path / "c.toml")
        assert_exact_roundtrip(rig, read_toml(tmp_path / "c.toml"))


def test_easymocap_roundtrip_exact(tmp_path: Path) -> None:
    rig = random_rig(np.random.default_rng(2), 4)
    intri, extri = write_easymocap(rig, tmp_path / "emc")
    assert intri.read_text().startswith("%YAML:1.0")
    for p in (intri, extri, tmp_path / "emc"):
        assert_exact_roundtrip(rig, load_rig(p))


def test_easymocap_refuses_names_that_are_not_keys(tmp_path: Path) -> None:
    c = reference_rig()[0]
    rig = Rig((Camera("cam 1", c.size, c.K, c.dist, c.R, c.t),))
    with pytest.raises(CalibrationError, match="'cam 1'"):
        write_easymocap(rig, tmp_path)


def test_easymocap_size_default_and_argument() -> None:
    rig = read_easymocap(GOLDEN / "intri.yml")
    assert rig["camA"].size == (640, 480)  # no W_/H_: 2 c + 1
    assert rig["camB"].size == (800, 600)  # W_/H_ keys win
    rig = read_easymocap(GOLDEN, size=(1000, 700))
    assert rig["camA"].size == (1000, 700) and rig["camB"].size == (800, 600)


def test_qca_distortion_options() -> None:
    raw = read_qca(GOLDEN / "rig.qca.txt")
    div = read_qca(GOLDEN / "rig.qca.txt", qca_distortion="div64")
    assert raw.names == ["camA", "camB"]  # the inactive camera is skipped
    np.testing.assert_array_equal(div["camA"].dist * 64, raw["camA"].dist)
    assert load_rig(GOLDEN / "rig.qca.txt", qca_distortion="div64")["camB"].dist[0] == -0.2 / 64
    with pytest.raises(CalibrationError, match="qca_distortion"):
        read_qca(GOLDEN / "rig.qca.txt", qca_distortion="half")  # type: ignore[arg-type]


def test_bouguet_folder_natural_order_and_size(tmp_path: Path) -> None:
    for i in (10, 2, 1):
        shutil.copy(GOLDEN / "bouguet" / "camA.cal", tmp_path / f"Camera{i}.cal")
    (tmp_path / "CALIB").mkdir()
    for i in (1, 2):
        shutil.copy(GOLDEN / "bouguet" / "camB.cal", tmp_path / "CALIB" / f"Camera{i}.cal")
    assert read_bouguet_folder(tmp_path).names == ["Camera1", "Camera2", "Camera10"]
    rig = load_rig(tmp_path / "CALIB", size=(320, 240))
    assert rig.names == ["Camera1", "Camera2"] and rig[0].size == (320, 240)
    cam = read_bouguet(GOLDEN / "bouguet" / "camB.cal")
    np.testing.assert_allclose(cam.center, [0.0, -4.0, 2.0], atol=1e-12)  # mm -> m


def test_units_auto_reads_mm_toml(tmp_path: Path) -> None:
    rig = reference_rig()
    mm = Rig(tuple(Camera(c.name, c.size, c.K, c.dist, c.R, c.t * 1000) for c in rig))
    write_toml(mm, tmp_path / "mm.toml")
    with pytest.warns(CalibrationWarning, match="as mm"):
        back = load_rig(tmp_path / "mm.toml")
    assert_same_rig(back, rig, tol=1e-12)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert np.allclose(load_rig(tmp_path / "mm.toml", units="m")[0].t, mm[0].t)
        assert_same_rig(load_rig(GOLDEN / "Calib.toml"), rig)  # metres stay metres, no warning


# ----------------------------------------------------------------------------- bad input
def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text)
    return p


def _golden_text(rel: str) -> str:
    return (GOLDEN / rel).read_text()


def _bad_cases(tmp_path: Path) -> list[tuple[Path, tuple[str, ...]]]:
    """(bad file, substrings the one-line message must contain)."""
    toml = _golden_text("Calib.toml")
    qca = _golden_text("rig.qca.txt")
    cal = (GOLDEN / "bouguet" / "camA.cal").read_text().split()
    intri, extri = _golden_text("intri.yml"), _golden_text("extri.yml")
    cases: list[tuple[Path, tuple[str, ...]]] = []
    # truncated / malformed
    cases.append((_write(tmp_path, "trunc.toml", toml[: len(toml) // 2]), ("trunc.toml", "TOML")))
    cases.append((_write(tmp_path, "trunc.qca.txt", qca[: len(qca) // 2]),
                  ("trunc.qca.txt", "XML")))
    cases.append((_write(tmp_path, "tr/intri.yml", intri[: len(intri) // 2]),
                  ("intri.yml", "line 15")))
    (tmp_path / "tr" / "extri.yml").write_text(extri)
    cases.append((_write(tmp_path, "trunc.cal", "\n".join(cal[:20])),
                  ("trunc.cal", "'trunc'", "values", "25", "20")))
    # wrong counts
    cases.append((_write(tmp_path, "count.toml", toml.replace("[ 1.8157749899217606, 0.0, 0.0]",
                                                              "[ 1.8157749899217606, 0.0]")),
                  ("count.toml", "'camB'", "'rotation'")))
    cases.append((_write(tmp_path, "cnt/intri.yml",
                         intri.replace("data: [-0.2, 0.05, 0.0, 0.0, 0.001]",
                                       "data: [-0.2, 0.05, 0.0]").replace("cols: 5\n  dt: d\n"
                                       "  data: [-0.2", "cols: 3\n  dt: d\n  data: [-0.2")),
                  ("intri.yml", "'camB'", "dist_camB", "3")))
    (tmp_path / "cnt" / "extri.yml").write_text(extri)
    # not a rotation
    cases.append((_write(tmp_path, "rot.qca.txt", qca.replace('r11="0.0" r12="1.0"',
                                                              'r11="0.5" r12="1.0"')),
                  ("rot.qca.txt", "'camA'", "r11..r33")))
    bad_rot = list(cal)
    bad_rot[10] = "0.3"
    cases.append((_write(tmp_path, "rot.cal", "\n".join(bad_rot)),
                  ("rot.cal", "'rot'", "Rc_ext", "rotation")))
    cases.append((_write(tmp_path, "rotm/extri.yml", extri.replace(
        "data: [1.0, 0.0, 0.0, 0.0, -0.2425", "data: [2.0, 0.0, 0.0, 0.0, -0.2425")),
        ("extri.yml", "'camB'", "Rot_camB")))
    (tmp_path / "rotm" / "intri.yml").write_text(intri)
    cases.append((_write(tmp_path, "rotr/extri.yml", extri.replace(
        "data: [1.8157749899217606, 0.0, 0.0]", "data: [1.7, 0.0, 0.0]")),
        ("extri.yml", "'camB'", "R_camB", "disagrees")))
    (tmp_path / "rotr" / "intri.yml").write_text(intri)
    # omc disagrees with Rc
    bad_om = list(cal)
    bad_om[22] = "1.4"
    cases.append((_write(tmp_path, "om.cal", "\n".join(bad_om)), ("om.cal", "'om'", "omc_ext")))
    # NaN
    cases.append((_write(tmp_path, "nan.toml",
                         toml.replace("800.0, 0.0, 319.5", "nan, 0.0, 319.5")),
                  ("nan.toml", "'camA'", "'matrix'", "NaN")))
    cases.append((_write(tmp_path, "nan.qca.txt", qca.replace('x="3000.0"', 'x="nan"')),
                  ("nan.qca.txt", "'camA'", "transform.x")))
    bad_nan = list(cal)
    bad_nan[20] = "nan"
    cases.append((_write(tmp_path, "nan.cal", "\n".join(bad_nan)), ("nan.cal", "'nan'", "Tc_ext")))
    # not a number, missing field
    bad_txt = list(cal)
    bad_txt[0] = "eight"
    cases.append((_write(tmp_path, "txt.cal", "\n".join(bad_txt)), ("txt.cal", "'txt'", "'fc'")))
    cases.append((_write(tmp_path, "miss.toml", toml.replace('distortions = [ -0.1, 0.01, 0.001, '
                                                             '-0.0005]\n', "")),
                  ("miss.toml", "'camA'", "'distortions'", "missing")))
    cases.append((_write(tmp_path, "miss/extri.yml", extri.replace("T_camB", "X_camB")),
                  ("extri.yml", "'camB'", "T_camB", "missing")))
    (tmp_path / "miss" / "intri.yml").write_text(intri)
    cases.append((_write(tmp_path, "lonely/intri.yml", intri), ("extri.yml", "missing")))
    return cases


def test_bad_files_raise_one_line_calibration_errors(tmp_path: Path) -> None:
    for path, parts in _bad_cases(tmp_path):
        with pytest.raises(CalibrationError) as info:
            load_rig(path)
        msg = str(info.value)
        assert isinstance(info.value, InputError)
        assert "\n" not in msg, msg
        for part in parts:
            assert part in msg, f"{path.name}: {part!r} not in {msg!r}"


def test_missing_file_and_bad_options(tmp_path: Path) -> None:
    with pytest.raises(CalibrationError, match="not found"):
        load_rig(tmp_path / "nope.toml")
    with pytest.raises(CalibrationError, match="'size'"):
        load_rig(GOLDEN / "bouguet", size=(0, 480))
    with pytest.raises(CalibrationError, match="'units'"):
        load_rig(GOLDEN / "Calib.toml", units="inch")


def test_check_image_size() -> None:
    rig = reference_rig()
    assert check_image_size(rig, "camA", (640, 480), "a.mp4") is rig["camA"]
    with pytest.warns(CalibrationWarning, match="within 1 %"):
        check_image_size(rig, "camB", (794, 600), "b.mp4")  # 0.75 % narrower, like 1080 / 1088
    with pytest.raises(CalibrationError) as info:
        check_image_size(rig, "camB", (640, 480), "videos/camB.mp4")
    msg = str(info.value)
    assert "videos/camB.mp4" in msg and "'camB'" in msg and "image size" in msg and "800×600" in msg
    with pytest.raises(CalibrationError, match="not in the calibration"):
        check_image_size(rig, "camZ", (640, 480), "z.mp4")


def test_check_image_size_pose2sim_case() -> None:
    rig = read_qca(_need(P2S / "calibration" / "Calib.qca.txt"))
    with pytest.warns(CalibrationWarning):
        check_image_size(rig, "cam01", (1080, 1920), "cam01.mp4")
    with pytest.raises(CalibrationError):
        check_image_size(rig, "cam01", (1920, 1080), "cam01.mp4")


# ----------------------------------------------------------------------------- CLI
def test_cli_bad_input_exits_2_with_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                             ) -> None:
    from swarmcap.cli import main

    bad = _write(tmp_path, "bad.cal", "1 2 3\n")
    assert main(["calib", "show", str(bad), "--no-png"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "bad.cal" in err and "'bad'" in err and "values" in err
    assert main(["calib", "convert", str(GOLDEN / "Calib.toml"), str(tmp_path / "x.json")]) == 2
    assert main(["calib", "show", str(tmp_path / "missing.toml"), "--no-png"]) == 2
    assert main(["calib", "show", str(GOLDEN / "bouguet"), "--size", "640by480"]) == 2


def test_cli_convert_and_show(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                              monkeypatch: pytest.MonkeyPatch) -> None:
    from swarmcap.cli import main

    ref = load_rig(GOLDEN / "rig.qca.txt")
    assert main(["calib", "convert", str(GOLDEN / "rig.qca.txt"), str(tmp_path / "c.toml")]) == 0
    assert_exact_roundtrip(ref, load_rig(tmp_path / "c.toml"))
    assert main(["calib", "convert", str(tmp_path / "c.toml"), str(tmp_path / "emc")]) == 0
    assert main(["calib", "convert", str(tmp_path / "c.toml"),
                 str(tmp_path / "emc2" / "intri.yml")]) == 0
    assert_exact_roundtrip(ref, load_rig(tmp_path / "emc"))
    assert_exact_roundtrip(ref, load_rig(tmp_path / "emc2" / "extri.yml"))
    capsys.readouterr()
    png = tmp_path / "r.png"
    assert main(["calib", "show", str(GOLDEN / "Calib.toml"), "--png", str(png)]) == 0
    out = capsys.readouterr().out
    assert "camA" in out and "camB" in out and "640×480" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    monkeypatch.chdir(tmp_path)  # default PNG path: ./<stem>_rig.png
    assert main(["calib", "show", str(GOLDEN / "bouguet")]) == 0
    assert (tmp_path / "bouguet_rig.png").stat().st_size > 1000


# ----------------------------------------------------------------------------- real data
def test_pose2sim_qca_equals_pose2sim_toml() -> None:
    qca_path = _need(P2S / "calibration" / "Calib.qca.txt")
    toml = load_rig(P2S / "calibration" / "Calib_qualisys.toml")
    raw = load_rig(qca_path)
    div = load_rig(qca_path, qca_distortion="div64")
    assert raw.names == ["cam01", "cam02", "cam03", "cam04"]
    for q, t in zip(raw, toml, strict=True):
        assert q.size == t.size == (1088, 1920)
        for a, b in ((q.K, t.K), (q.R, t.R), (q.t, t.t)):
            assert np.abs(a - b).max() <= 1e-9
        assert np.abs(q.dist - t.dist).max() > 1e-3  # raw ≠ Pose2Sim's /64
    assert_same_rig(div, toml, tol=1e-15, names=False)  # div64 reproduces Pose2Sim exactly




def _read_trc_world(path: Path) -> tuple[list[str], np.ndarray]:
    """Tiny private TRC reader: names, xyz (T, M, 3) in world Z-up m = (Z, X, Y) of the file."""
    lines = path.read_text().splitlines()
    assert lines[2].split("\t")[4] == "m"  # header line 3, column Units
    names = [n for n in lines[3].split("\t")[2:] if n.strip()]
    rows = [ln.split("\t") for ln in lines[5:] if ln.strip()]
    vals = np.array([[float(v) if v.strip() else np.nan for v in r[2:2 + 3 * len(names)]]
                     for r in rows])
    return names, vals.reshape(len(rows), len(names), 3)[..., [2, 0, 1]]


def _reprojection_medians(rig: Rig) -> list[float]:
    trial = P2S / "balancing_trial"
    names, xyz = _read_trc_world(
        trial / "pose3d_pose2sim_triangulated" / "S00_P00_T01_BalancingTrial_0-100.trc")
    uv = rig.project(xyz)  # (C, T, M, 2)
    ids = [_BODY25B[n] for n in names]
    medians = []
    for ci in range(len(rig)):
        errs = []
        for k in range(xyz.shape[0]):
            cam = f"cam0{ci + 1}"
            f = trial / "pose2d_openpose_body25b" / f"{cam}_json" / f"{cam}.{k:04d}.json"
            people = read_openpose_json(f)
            if not people:
                continue
            kp = people[0][ids]
            ok = (kp[:, 2] > 0.3) & np.all(np.isfinite(uv[ci, k]), axis=1)
            errs.append(np.linalg.norm(uv[ci, k][ok] - kp[ok, :2], axis=1))
        medians.append(float(np.median(np.concatenate(errs))))
    return medians


def test_pose2sim_keypoints_reproject_onto_openpose() -> None:
    """Medians measured: raw 11.4/8.1/17.2/9.4 px, div64 = toml 11.4/7.9/17.2/9.1 px."""
    _need(P2S / "balancing_trial" / "pose2d_openpose_body25b")
    for mode in ("raw", "div64"):
        med = _reprojection_medians(load_rig(P2S / "calibration" / "Calib.qca.txt",
                                             qca_distortion=mode))
        assert all(m < 20.0 for m in med), (mode, med)
    med = _reprojection_medians(load_rig(P2S / "calibration" / "Calib_qualisys.toml"))
    np.testing.assert_allclose(med, [11.4, 7.9, 17.2, 9.1], atol=0.1)  # PROVENANCE.md's figures


def test_parsec_pelvis_projects_into_every_foreground_mask() -> None:
    import cv2

    rig = load_rig(_need(PARSEC / "CALIB"))
    assert rig.names == ["Camera1", "Camera2", "Camera3", "Camera4"]
    assert all(c.size == (640, 480) for c in rig)
    np.testing.assert_allclose(rig.centers[0], [2.761, 2.547, 2.539], atol=1e-3)
    pose = np.array((PARSEC / "InitialPose.txt").read_text().split(), dtype=np.float64)
    assert pose.size == 31
    pelvis = pose[3:6] / 1000.0  # mm -> m
    uv = rig.project(pelvis)  # (4, 2)
    for n, (cam, (u, v)) in enumerate(zip(rig, uv, strict=True), start=1):
        mask = cv2.imread(str(PARSEC / f"FG{n}" / "image0000.bmp"), cv2.IMREAD_GRAYSCALE)
        assert mask is not None and mask.shape == (cam.height, cam.width)
        col, row = int(u + 0.5), int(v + 0.5)  # bodytrack's sampling rule
        assert 0 <= col < cam.width and 0 <= row < cam.height
        assert mask[row, col] > 0, f"{cam.name}: pelvis at ({u:.1f}, {v:.1f}) is background"
