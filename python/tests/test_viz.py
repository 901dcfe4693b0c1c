"""melarm.viz: the scene data, the self-contained HTML file, the command
line, and the page in a real browser (Debian's chromium, headless).

The browser test is skipped only when no chromium is installed
(``scripts/test`` installs it).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest
import synthetic_run as syn

import melarm
from melarm import viz
from melarm.plot import Layout, load_run, rpy_to_matrix

pytest.importorskip("meshcat", reason="melarm.viz needs meshcat (pip install melarm[viz])")


def _embedded(html: str, element_id: str) -> object:
    m = re.search(rf'<script type="application/json" id="{element_id}">(.*?)</script>', html, re.S)
    assert m, element_id
    return json.loads(m.group(1))


def _quat_to_matrix(q: np.ndarray) -> np.ndarray:
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def test_scene_data_is_fk_of_the_log(tmp_path: Path) -> None:
    syn.write_run(tmp_path)
    run = load_run(tmp_path)
    d = viz.scene_data(tmp_path, fps=10)
    n = d["frames"]
    assert n == int(np.floor((run.t[-1] - run.t[0]) * 10 + 1e-9)) + 1 or n == int((run.t[-1] - run.t[0]) * 10) + 2
    rows = np.searchsorted(run.t, np.array(d["t"]) + 1e-4, side="right") - 1
    np.testing.assert_allclose(d["t"], run.t[rows], atol=1e-4)
    lay = Layout()
    pr = melarm.Arm("right").fk(run.q_right[rows])
    pl = melarm.Arm("left").fk(run.q_left[rows])
    right = np.array(d["right"]).reshape(n, 3, 3)
    left = np.array(d["left"]).reshape(n, 3, 3)
    np.testing.assert_allclose(right[:, 2], pr.hand + lay.right_shoulder, atol=1e-5)
    np.testing.assert_allclose(right[:, 0], pr.elbow + lay.right_shoulder, atol=1e-5)
    np.testing.assert_allclose(left[:, 1], pl.wrist + lay.left_shoulder, atol=1e-5)
    np.testing.assert_allclose(np.array(d["box"]).reshape(n, 3), run.box_pos[rows], atol=1e-5)
    box_R = _quat_to_matrix(np.array(d["box_q"]).reshape(n, 4))
    np.testing.assert_allclose(box_R, rpy_to_matrix(run.box_rpy[rows]), atol=1e-4)
    hand_R = _quat_to_matrix(np.array(d["left_q"]).reshape(n, 4))
    np.testing.assert_allclose(hand_R, pl.hand_rotation, atol=1e-4)
    np.testing.assert_allclose(d["layout"]["left_shoulder"], [-0.4, 0, 0])
    assert d["phase"][0] == 0 and d["phase_names"][2] == "transfer"
    assert d["force_scale"] > 0
    # The last row is always shown; max_frames caps the count.
    assert rows[-1] == len(run) - 1
    assert viz.scene_data(tmp_path, fps=1000, max_frames=50)["frames"] == 50


def test_no_force_arrow_while_nothing_is_held() -> None:
    """The slave's force estimate is NaN in the log until the grip closes:
    the page gets null there (no arrow, no |F| figure), numbers after."""
    import melarm

    res = melarm.simulate_transfer()
    d = viz.scene_data(res, fps=10)
    force = np.asarray(d["force"], dtype=object).reshape(-1, 3)
    phase = np.asarray(d["phase"])
    held = (phase == 2) | (phase == 3)
    assert held.any() and (~held).any()
    assert all(v is None for v in force[~held].ravel())
    assert all(isinstance(v, float) for v in force[held].ravel())
    # And the log itself: NaN, not the kN spike of the singular start.
    f = res.log["force_est_x"]
    assert np.isnan(f[res.log["phase"] < 2]).all()
    assert np.isfinite(f[(res.log["phase"] >= 2) & (res.log["phase"] <= 3)]).all()
    assert np.abs(f[np.isfinite(f)]).max() < 500.0
    assert "force_cond" in res.log


def test_rpy_matches_the_sims_convention() -> None:
    r, p, y = 0.3, -0.2, 0.7
    Rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    Ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    Rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    np.testing.assert_allclose(rpy_to_matrix([r, p, y]), Rz @ Ry @ Rx)


def test_save_html_is_self_contained(tmp_path: Path) -> None:
    res = syn.FakeResult()
    out = viz.save_html(res, tmp_path / "sub" / "run.html", fps=15)
    html = out.read_text()
    # The meshcat bundle is inlined, read from the installed package.
    bundle = viz.bundle_path().read_text()
    assert bundle[:2000] in html and len(html) > len(bundle)
    assert "MeshCat.Viewer" in html and "handle_command" in html
    data = _embedded(html, "melarm-data")
    assert isinstance(data, dict)
    assert data == json.loads(json.dumps(viz.scene_data(res, fps=15) | {"autoplay": True}))
    objects = _embedded(html, "melarm-objects")
    assert isinstance(objects, dict)
    for path in ("/melarm/right/upper", "/melarm/left/fore", "/melarm/box", "/melarm/table", "/melarm/force/shaft"):
        assert path in objects, path
    assert objects["/melarm/right/upper"]["materials"][0]["color"] == 0xE4572E
    assert objects["/melarm/left/upper"]["materials"][0]["color"] == 0x2E86DE
    assert objects["/melarm/box"]["geometries"][0]["width"] == pytest.approx(0.40)
    # Nothing is fetched from the network: no external scripts, styles,
    # images or fonts.
    assert not re.search(r"<script[^>]*\bsrc\s*=", html, re.I)
    assert not re.search(r"""\b(src|href)\s*=\s*["']?\s*(https?:)?//""", html, re.I)
    assert not re.search(r"url\(\s*['\"]?(https?:)?//", html, re.I)
    assert "<link" not in html.lower()
    # One </script> per <script>: the inlined code cannot close its element early.
    assert html.count("<script") == html.count("</script>")
    assert "play" in html and 'type="range"' in html


def test_save_html_uses_the_summarys_layout(tmp_path: Path) -> None:
    res = syn.FakeResult()
    res.summary["config"]["layout"]["box_size"] = [0.5, 0.3, 0.3]
    html = viz.save_html(res, tmp_path / "a.html").read_text()
    assert _embedded(html, "melarm-objects")["/melarm/box"]["geometries"][0]["width"] == 0.5  # type: ignore[index]
    lay = Layout(shoulder_separation=1.0)
    d = viz.scene_data(res, layout=lay)
    assert d["layout"]["right_shoulder"] == [0.5, 0.0, 0.0]


def test_cli(tmp_path: Path) -> None:
    syn.write_run(tmp_path / "out")
    env = dict(os.environ)
    r = subprocess.run(
        [sys.executable, "-m", "melarm.viz", str(tmp_path / "out"), "-o", str(tmp_path / "run.html"), "--fps", "10"],
        capture_output=True, text=True, env=env,
    )
    assert r.returncode == 0, r.stderr
    assert "wrote" in r.stdout and (tmp_path / "run.html").stat().st_size > 100_000
    r = subprocess.run([sys.executable, "-m", "melarm.viz", str(tmp_path / "missing")], capture_output=True, text=True)
    assert r.returncode == 2 and "no transfer log" in r.stderr


def test_missing_meshcat_says_how_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    import importlib.util

    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None)
    with pytest.raises(ImportError, match=r"pip install melarm\[viz\]"):
        viz.save_html(syn.FakeResult(), "unused.html")


# --------------------------------------------------------------------------
# In a real browser.


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        p = shutil.which(name)
        if p:
            return p
    return None


def read_png(path: Path) -> np.ndarray:
    """A PNG as an (h, w, channels) uint8 array: with Pillow (a dependency
    of meshcat and matplotlib) when present, else with the stdlib's zlib."""
    try:
        from PIL import Image
    except ImportError:
        return _read_png_stdlib(path)
    with Image.open(path) as im:
        return np.asarray(im.convert("RGBA"))


def _read_png_stdlib(path: Path) -> np.ndarray:
    """An 8-bit RGB or RGBA non-interlaced PNG, decoded with zlib."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat = 8, b""
    w = h = color_type = 0
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind = data[pos + 4:pos + 8]
        chunk = data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            w, h, bit_depth, color_type, _, _, interlace = struct.unpack(">IIBBBBB", chunk)
            assert bit_depth == 8 and color_type in (2, 6) and interlace == 0, (bit_depth, color_type, interlace)
        elif kind == b"IDAT":
            idat += chunk
        elif kind == b"IEND":
            break
    ch = 4 if color_type == 6 else 3
    stride = w * ch
    raw = zlib.decompress(idat)
    out = bytearray(h * stride)
    prev = bytearray(stride)
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)]
        cur = bytearray(line)
        if f == 1:
            for x in range(ch, stride):
                cur[x] = (cur[x] + cur[x - ch]) & 0xFF
        elif f == 2:
            for x in range(stride):
                cur[x] = (cur[x] + prev[x]) & 0xFF
        elif f == 3:
            for x in range(stride):
                a = cur[x - ch] if x >= ch else 0
                cur[x] = (cur[x] + ((a + prev[x]) >> 1)) & 0xFF
        elif f == 4:
            for x in range(stride):
                a = cur[x - ch] if x >= ch else 0
                b = prev[x]
                c = prev[x - ch] if x >= ch else 0
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                cur[x] = (cur[x] + (a if pa <= pb and pa <= pc else (b if pb <= pc else c))) & 0xFF
        out[y * stride:(y + 1) * stride] = cur
        prev = cur
    return np.frombuffer(bytes(out), dtype=np.uint8).reshape(h, w, ch)


def _hue_mask(img: np.ndarray, color: str, tol_deg: float = 12.0) -> np.ndarray:
    """Pixels of (about) the hue of ``color``, saturated and not too dark:
    the colour under the scene's lighting."""
    rgb = img[..., :3].astype(float) / 255
    mx, mn = rgb.max(-1), rgb.min(-1)
    d = np.where(mx - mn > 0, mx - mn, 1)
    r, g, b = np.moveaxis(rgb, -1, 0)
    hue = np.where(mx == r, (g - b) / d % 6, np.where(mx == g, (b - r) / d + 2, (r - g) / d + 4)) * 60
    sat = np.where(mx > 0, (mx - mn) / np.where(mx > 0, mx, 1), 0)
    c = np.array([int(color[i:i + 2], 16) for i in (1, 3, 5)]) / 255
    cm, cn = c.max(), c.min()
    cr, cg, cb = c
    ch = ((cg - cb) / (cm - cn) % 6 if cm == cr else ((cb - cr) / (cm - cn) + 2 if cm == cg else (cr - cg) / (cm - cn) + 4)) * 60
    dh = np.abs((hue - ch + 180) % 360 - 180)
    return (dh < tol_deg) & (sat > 0.45) & (mx > 0.25)


def _render(browser: str, page: Path, shot: Path, fragment: str = "") -> str:
    cmd = [
        browser, "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
        "--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--window-size=1024,768",
        f"--user-data-dir={shot.parent / 'chromium-profile'}", "--no-first-run",
        f"--screenshot={shot}", "--virtual-time-budget=5000", "--enable-logging=stderr", "--v=0",
        page.resolve().as_uri() + fragment,
    ]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=90)
    assert shot.is_file(), f"no screenshot (exit {r.returncode}):\n{r.stderr[-3000:]}"
    return r.stderr


def _console(stderr: str) -> list[str]:
    return [ln for ln in stderr.splitlines() if ":CONSOLE" in ln]


def _js_errors(stderr: str) -> list[str]:
    return [ln for ln in _console(stderr) if "Uncaught" in ln or "console.error:" in ln or "ERROR:CONSOLE" in ln]


@pytest.fixture(scope="module")
def browser() -> str:
    b = _chromium()
    if b is None:
        pytest.skip("chromium is not installed (scripts/test installs Debian's chromium)")
    return b


def test_page_renders_in_chromium(browser: str, tmp_path: Path) -> None:
    page = viz.save_html(syn.FakeResult(), tmp_path / "run.html", fps=15)
    shot = tmp_path / "shot.png"
    # Paused at a frame early in the transfer phase: the box held by both
    # hands, the slave's estimated force large enough to see its arrow.
    frame = 34
    assert viz.scene_data(syn.FakeResult(), fps=15)["phase"][frame] == 2
    stderr = _render(browser, page, shot, f"#frame={frame}")
    console = _console(stderr)
    assert any("melarm viewer ready" in ln and "0 errors" in ln for ln in console), "\n".join(console) or stderr[-3000:]
    assert not _js_errors(stderr), "\n".join(_js_errors(stderr))
    img = read_png(shot)
    assert img.shape[:2] == (768, 1024)
    # Inside the 3D pane (the legend's colour swatches are tiny and above).
    pane = img[150:720]
    for name, color, least in (
        ("right arm", viz.RIGHT_COLOR, 1500),
        ("left arm", viz.LEFT_COLOR, 1500),
        ("box", viz.BOX_COLOR, 1500),
        ("force arrow", viz.FORCE_COLOR, 60),
    ):
        n = int(_hue_mask(pane, color).sum())
        assert n > least, f"{name} ({color}): only {n} pixels of its colour in the screenshot {shot}"
    # The table (grey) fills the lower middle of the view.
    table = pane[350:500, 420:640, :3].astype(int)
    assert (np.abs(table - [0x9A, 0xA5, 0xA8]).max(-1) < 60).mean() > 0.3
    # Not a blank page: many distinct colours.
    assert len(np.unique(pane[..., :3].reshape(-1, 3), axis=0)) > 500


def test_browser_check_catches_javascript_errors(browser: str, tmp_path: Path) -> None:
    """The error capture works: a page that throws is caught."""
    page = viz.save_html(syn.FakeResult(), tmp_path / "bad.html", fps=5)
    html = page.read_text().replace("const THREE = MeshCat.THREE;", "const THREE = MeshCat.THREE; undefinedCall();", 1)
    page.write_text(html)
    stderr = _render(browser, page, tmp_path / "bad.png")
    assert any("undefinedCall" in ln for ln in _js_errors(stderr)), "\n".join(_console(stderr))
