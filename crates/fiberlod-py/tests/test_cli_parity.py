"""The package against the ``fiberlod`` command line: same files, same images, same numbers.

Both run the same Rust library code on the same machine, so every comparison
here is exact unless its docstring says otherwise: arrays with
``np.array_equal`` (bit for bit; the EXRs both sides write are float32 and
round-trip exactly), files byte for byte, and printed numbers as the command
line's own rounding of the same value (formatted here as Rust formats it).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import fiberlod
from conftest import Cli, rust_e


# --- patterns and map files -------------------------------------------------


@pytest.mark.parametrize("name", fiberlod.PATTERNS)
def test_pattern_equals_cli_exr(cli: Cli, tmp_path: Path, name: str) -> None:
    """``fiberlod pattern NAME -o m.exr`` holds exactly ``pattern(NAME, coverage=True)`` (EXR is bit-exact)."""
    cli.run("pattern", name, "-o", "m.exr", cwd=tmp_path)
    t = fiberlod.pattern(name, coverage=True)
    assert t.shape == (256, 256, 4) and t.dtype == np.float32
    assert np.array_equal(fiberlod.load_map(tmp_path / "m.exr", coverage=True), t)
    assert np.array_equal(fiberlod.pattern(name), t[..., :3])
    # Not trivially equal: the pattern has gaps and tangents in every direction.
    assert 0.5 < t[..., 3].mean() < 1.0 and t[..., :3].std(axis=(0, 1)).min() > 0.1


def test_pattern_parameters_equal_cli(cli: Cli, tmp_path: Path) -> None:
    """Every pattern option maps to the CLI's flag: the files are identical byte for byte (map and preview)."""
    cli.run(
        "pattern", "twill", "--resolution", 64, "--repeats", 4, "--yarn-width", 0.7, "--twist=-20",
        "--dip", 20, "--seed", 7, "-o", "cli.png", cwd=tmp_path,
    )  # fmt: skip
    t = fiberlod.pattern("twill", 64, 7, repeats=4, yarn_width=0.7, twist=-20, dip=20, coverage=True)
    fiberlod.save_map(tmp_path / "py.png", t, preview=tmp_path / "py.preview.png")
    assert (tmp_path / "py.png").read_bytes() == (tmp_path / "cli.png").read_bytes()
    assert (tmp_path / "py.preview.png").read_bytes() == (tmp_path / "cli.preview.png").read_bytes()
    # A different seed gives a different map (the jitter is seeded).
    assert not np.array_equal(fiberlod.pattern("twill", 64, 8, repeats=4, yarn_width=0.7, twist=-20, dip=20), t[..., :3])


def test_load_map_of_cli_png(cli: Cli, tmp_path: Path) -> None:
    """A 16-bit PNG loads as the CLI loads it: baking it gives the CLI's bake of that PNG, byte for byte.

    Against the float pattern, the PNG's tangents are within 2 quantisation steps of 16 bits
    (2·2/65535: half a step per channel, doubled for the renormalisation), the library's own
    round-trip bound.
    """
    cli.run("pattern", "knit", "-o", "k.png", cwd=tmp_path)
    cli.run("bake", "k.png", "-k", 8, "-o", "cli.flbake", cwd=tmp_path)
    t = fiberlod.load_map(tmp_path / "k.png", coverage=True)
    fiberlod.bake(t, k=8).save(tmp_path / "py.flbake")
    assert (tmp_path / "py.flbake").read_bytes() == (tmp_path / "cli.flbake").read_bytes()
    exact = fiberlod.pattern("knit", coverage=True)
    assert np.abs(t - exact).max() <= 2 * 2 / 65535
    assert np.array_equal(t[..., 3], exact[..., 3])


# --- bakes ------------------------------------------------------------------


def inspect_numbers(text: str) -> dict[str, object]:
    """The numbers ``fiberlod inspect FILE.flbake`` prints."""
    out: dict[str, object] = {}
    m = re.search(r"format version (\d+)", text)
    out["format_version"] = int(m.group(1))
    m = re.search(r"size\s+(\d+)×(\d+), (\d+) levels", text)
    out["size"], out["levels"] = int(m.group(1)), int(m.group(3))
    m = re.search(r"clusters\s+K = (\d+), (\w+) \(seed (\d+)\)", text)
    out["k"], out["clusters"], out["seed"] = int(m.group(1)), m.group(2), int(m.group(3))
    out["covariance"] = re.search(r"covariance\s+(yes|no)", text).group(1) == "yes"
    out["coverage_mean"] = re.search(r"coverage\s+mean (\S+)", text).group(1)
    m = re.search(r"memory\s+(\S+) MiB in memory and on disk \(the full pyramid: (\S+) MiB\)", text)
    out["bytes"], out["full_bytes"] = m.group(1), m.group(2)
    m = re.search(r"(\d+) layers × \d+ mips .*: (\S+) MiB as rgba16float, (\S+) MiB as rgba32float", text)
    out["gpu_layers"], out["gpu16"], out["gpu32"] = int(m.group(1)), m.group(2), m.group(3)
    per = re.search(r"GPU per method\s+(.*) \(rgba16float", text).group(1)
    out["gpu_method"] = {name: mib for name, mib in re.findall(r"([\w-]+) (\S+) MiB", per)}
    rows = re.findall(
        r"^\s+(\d+)\s+\(\s*(\S+),\s*(\S+),\s*(\S+)\)\s+(\S+)%\s+(\S+) \((\S+)\)$", text, flags=re.MULTILINE
    )
    out["rows"] = [r[1:] for r in rows]
    return out


def info_as_printed(info: dict) -> dict[str, object]:
    """``Bake.info()`` formatted with ``fiberlod inspect``'s rounding."""
    mib = lambda b: f"{b / 2**20:.2f}"  # noqa: E731
    return {
        "format_version": info["format_version"],
        "size": info["size"],
        "levels": info["levels"],
        "k": info["k"],
        "clusters": info["clusters"],
        "seed": info["seed"],
        "covariance": info["covariance"],
        "coverage_mean": f"{info['coverage_mean']:.4f}",
        "bytes": mib(info["bytes"]),
        "full_bytes": mib(info["full_bytes"]),
        "gpu_layers": info["gpu_layers"],
        "gpu16": mib(info["gpu_bytes_rgba16f"]),
        "gpu32": mib(info["gpu_bytes_rgba32f"]),
        "gpu_method": {m: mib(b) for m, b in info["gpu_method_bytes"].items()},
        "rows": [
            (f"{d[0]:.3f}", f"{d[1]:.3f}", f"{d[2]:.3f}", f"{100 * o:.2f}", f"{r:.4f}", f"{k:.1f}")
            for d, o, r, k in zip(info["directions"], info["occupancy"], info["mean_resultant_length"], info["kappa"])
        ],
    }


@pytest.mark.parametrize(
    "pattern, k, clusters, seed, covariance",
    [("knit", 16, "adaptive", 1, True), ("plain", 5, "fixed", 3, False), ("satin", 12, "adaptive", 9, False)],
)
def test_bake_and_info_equal_cli(
    cli: Cli, tmp_path: Path, pattern: str, k: int, clusters: str, seed: int, covariance: bool
) -> None:
    """``fiberlod bake`` and ``bake`` write the same .flbake, byte for byte; ``info()`` is what ``inspect`` prints."""
    flags = ["--no-covariance"] if not covariance else []
    cli.run("bake", f"builtin:{pattern}", "-k", k, "--clusters", clusters, "--seed", seed, *flags, "-o", "c.flbake", cwd=tmp_path)
    b = fiberlod.bake(f"builtin:{pattern}", k=k, clusters=clusters, seed=seed, covariance=covariance)
    b.save(tmp_path / "p.flbake")
    assert (tmp_path / "p.flbake").read_bytes() == (tmp_path / "c.flbake").read_bytes()
    # The same from an array of the pattern.
    b2 = fiberlod.bake(fiberlod.pattern(pattern, coverage=True), k, clusters, seed, covariance=covariance)
    assert b2.info() == b.info()
    printed = inspect_numbers(cli.run("inspect", "c.flbake", cwd=tmp_path).stdout)
    info = fiberlod.load_bake(tmp_path / "c.flbake").info()
    assert info == b.info()
    assert (info["k"], info["clusters"], info["seed"], info["covariance"]) == (k, clusters, seed, covariance)
    assert len(printed["rows"]) == k
    assert info_as_printed(info) == printed
    assert (b.size, b.levels, b.k, b.clusters, b.seed, b.covariance) == (256, 9, k, clusters, seed, covariance)
    assert b.options() == {"k": k, "clusters": clusters, "seed": seed, "covariance": covariance}


# --- render-ortho -------------------------------------------------------------


def render_cli(cli: Cli, cwd: Path, *args: object) -> tuple[np.ndarray, str]:
    """``fiberlod render-ortho ARGS -o out.exr``: the image and the printed line."""
    done = cli.run("render-ortho", *args, "-o", "out.exr", cwd=cwd)
    return fiberlod.load_image(cwd / "out.exr"), done.stdout


@pytest.mark.parametrize("method", [*fiberlod.METHODS, "vmf:near", "reference"])
def test_render_ortho_equals_cli(cli: Cli, tmp_path: Path, method: str) -> None:
    """``render_ortho`` on a map is ``fiberlod render-ortho MAP`` (baked on the fly alike), bit for bit.

    The printed relative MSE and mean ꟻLIP against the exact reference are what ``rel_mse`` and
    ``flip`` give for the Python images, to the printed digits. The PNG beside the EXR is
    ``save_image`` at the reference's exposure, byte for byte.
    """
    img_cli, line = render_cli(cli, tmp_path, "builtin:knit", "--method", method, "--config", "B1", "--lod", 4, "--size", 48)
    img = fiberlod.render_ortho("builtin:knit", method, "B1", lod=4, size=48)
    assert img.shape == (48, 48, 3) and img.dtype == np.float32
    assert np.array_equal(img, img_cli)
    ref = fiberlod.reference_ortho("builtin:knit", "B1", lod=4, size=48)
    m = re.search(r"relative MSE (\S+), mean ꟻLIP (\S+)$", line.strip())
    assert m, line
    assert rust_e(fiberlod.rel_mse(img, ref), 3) == m.group(1)
    assert f"{fiberlod.flip(img, ref):.4f}" == m.group(2)
    fiberlod.save_image(tmp_path / "py.png", img, exposure=fiberlod.exposure_for(ref))
    assert (tmp_path / "py.png").read_bytes() == (tmp_path / "out.png").read_bytes()
    if method == "reference":
        assert np.array_equal(img, ref)
    else:
        assert fiberlod.rel_mse(img, ref) > 0  # a filter, not the reference


def test_render_ortho_options_equal_cli(cli: Cli, tmp_path: Path) -> None:
    """Explicit directions, a fractional LoD, a W×H size, an offset, K and a material, each as the CLI's flag (bit for bit)."""
    args = ["--wi", "120,90", "--wo", "70,200", "--lod", 2.5, "--size", "40x24", "--offset", "3.5,-7", "-k", 6, "--material", "silk"]
    img_cli, _ = render_cli(cli, tmp_path, "builtin:plain", "--method", "vmf", *args)
    light = (fiberlod.direction(120, 90), fiberlod.direction(70, 200))
    img = fiberlod.render_ortho("builtin:plain", "vmf", light, 2.5, (40, 24), offset=(3.5, -7), k=6, material="silk")
    assert img.shape == (24, 40, 3)
    assert np.array_equal(img, img_cli)
    ref_cli, _ = render_cli(cli, tmp_path, "builtin:plain", "--method", "reference", *args)
    ref = fiberlod.reference_ortho("builtin:plain", light, 2.5, (40, 24), offset=(3.5, -7), material=fiberlod.Material("silk"))
    assert np.array_equal(ref, ref_cli)
    # The options matter: the demo material gives another image.
    assert not np.array_equal(fiberlod.reference_ortho("builtin:plain", light, 2.5, (40, 24), offset=(3.5, -7)), ref)


@pytest.mark.parametrize("config", list(fiberlod.CONFIGS))
def test_render_ortho_with_a_bake_equals_cli(cli: Cli, tmp_path: Path, config: str) -> None:
    """``render_ortho(Bake, ...)`` is ``render-ortho --bake FILE`` (vmf-paper on its own fixed, covariance-free bake), bit for bit.

    ``config=(direction(wi), direction(wo))`` with the table's angles is the named configuration, bit for bit.
    """
    opts = fiberlod.bake_options("vmf-paper", k=8)
    assert opts == {"k": 8, "clusters": "fixed", "seed": 1, "covariance": False}
    b = fiberlod.bake("builtin:knit", **opts)
    assert b.suits("vmf-paper") and not b.suits("vmf")
    b.save(tmp_path / "b.flbake")
    img_cli, _ = render_cli(cli, tmp_path, "builtin:knit", "--method", "vmf-paper", "--bake", "b.flbake", "--config", config, "--lod", 3, "--size", 32)
    img = fiberlod.render_ortho(b, "vmf-paper", config, 3, 32)
    assert np.array_equal(img, img_cli)
    (ti, pi), (to, po) = fiberlod.CONFIGS[config]
    light = (fiberlod.direction(ti, pi), fiberlod.direction(to, po))
    assert np.array_equal(fiberlod.render_ortho(b, "vmf-paper", light, 3, 32), img)
    # The reference from the bake's level 0 is the map's.
    assert np.array_equal(fiberlod.reference_ortho(b, config, 3, 32), fiberlod.reference_ortho("builtin:knit", config, 3, 32))


# --- diff ---------------------------------------------------------------------


def diff_numbers(text: str) -> dict[str, str]:
    """The numbers ``fiberlod diff`` prints."""
    return {
        "mse": re.search(r"^MSE\s+(\S+)", text, re.M).group(1),
        "rel": re.search(r"^relative MSE (\S+)", text, re.M).group(1),
        "flip": re.search(r"^mean ꟻLIP\s+(\S+)", text, re.M).group(1),
        "exposure": re.search(r"exposure (\S+) from the reference", text).group(1),
        "lit": re.search(r"lit pixels (\S+)", text).group(1),
    }


@pytest.mark.parametrize("method, ppd", [("vmf", 67.0), ("naive", 30.0), ("toksvig", 250.0)])
def test_diff_numbers_equal_cli(cli: Cli, tmp_path: Path, method: str, ppd: float) -> None:
    """``fiberlod diff`` of two EXRs prints ``mse``, ``rel_mse``, ``flip`` and ``exposure_for`` of the arrays.

    "lit pixels" is the mean of ``flip(..., return_map=True)``'s map over the pixels where either
    image has light, summed in f64: the map is ꟻLIP's per-pixel error, not just its mean.
    """
    t = fiberlod.pattern("knit", 64, coverage=True)
    test = fiberlod.render_ortho(t, method, "F2", lod=2, size=(32, 20))
    ref = fiberlod.reference_ortho(t, "F2", lod=2, size=(32, 20))
    test[:4] = 0.0  # black rows in both: the lit-pixel mean differs from the whole image's
    ref[:4] = 0.0
    fiberlod.save_image(tmp_path / "t.exr", test)
    fiberlod.save_image(tmp_path / "r.exr", ref)
    assert np.array_equal(fiberlod.load_image(tmp_path / "t.exr"), test)
    printed = diff_numbers(cli.run("diff", "t.exr", "r.exr", "--ppd", ppd, cwd=tmp_path).stdout)
    mean, fmap = fiberlod.flip(test, ref, ppd=ppd, return_map=True)
    assert fmap.shape == (20, 32) and fmap.dtype == np.float32
    assert abs(fmap.astype(np.float64).mean() - mean) < 1e-6
    lit = (test.max(axis=2) > 0) | (ref.max(axis=2) > 0)
    assert 0 < lit.mean() < 1
    mine = {
        "mse": rust_e(fiberlod.mse(test, ref), 4),
        "rel": rust_e(fiberlod.rel_mse(test, ref), 4),
        "flip": f"{mean:.4f}",
        "exposure": f"{fiberlod.exposure_for(ref):.3f}",
        "lit": f"{fmap[lit].astype(np.float64).mean():.4f}",
    }
    assert mine == printed
    assert mean == fiberlod.flip(test, ref, fiberlod.exposure_for(ref), ppd)
    assert fiberlod.rel_mse(test, ref) > 0 and mean > 0


# --- the library's identities, through the package ----------------------------------


def test_filter_at_pixel_centres_is_render_ortho() -> None:
    """``Bake.filter`` at the plane's pixel centres and LoD is ``render_ortho``, value for value (one code path)."""
    b = fiberlod.bake(fiberlod.pattern("knit", 64, coverage=True), k=8)
    size, lod = 16, 2.0
    x = (np.arange(size) + 0.5) * 2**lod / 64
    u, v = np.meshgrid(x, x)
    uv = np.stack([u, v], axis=-1).astype(np.float32)
    wi, wo = fiberlod.direction(150, 0), fiberlod.direction(25, 180)
    for method in fiberlod.METHODS:
        got = b.filter(method, uv, lod, wi, wo)
        assert got.shape == (size, size, 3)
        assert np.array_equal(got, fiberlod.render_ortho(b, method, (wi, wo), lod, size))
        rows = b.filter(method, uv.reshape(-1, 2), np.full(size * size, lod), np.tile(wi, (size * size, 1)), wo)
        assert np.array_equal(rows, got.reshape(-1, 3))


def test_texel_response_is_the_lod0_reference(cli: Cli, tmp_path: Path) -> None:
    """At LoD 0 the exact reference is each texel's response: ``texel_response`` against ``render-ortho --method reference --lod 0``.

    Tolerance: relative 1e-6 per value. The reference takes each pixel from a summed-area table in
    f64 (differences of prefix sums up to ~1e4), so it can round to the neighbouring float32 of
    the texel's own response; the f64 error is ~1e-12 of 1e4, far below 1e-6 of any value.
    """
    cli.run("render-ortho", "builtin:satin", "--method", "reference", "--config", "F1", "--lod", 0, "--size", 256, "-o", "r.exr", cwd=tmp_path)
    ref = fiberlod.load_image(tmp_path / "r.exr")
    rho = fiberlod.texel_response("builtin:satin", fiberlod.direction(35, 0), fiberlod.direction(25, 180))
    assert rho.shape == (256, 256, 3)
    np.testing.assert_allclose(rho, ref, rtol=1e-6, atol=1e-12)
    assert rho.max() > 0.1 and (rho == 0).any()  # highlights and gaps both


def test_renormalisation_warning_equals_cli(cli: Cli, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Tangents 5 % too long load renormalised, with the CLI's ``warning:`` line as a ``UserWarning``.

    The loaded map is then the unit one up to 2⁻²² per component: the float32 rounding of
    ``1.05 · t`` when it is written (≤ 2⁻²⁴ per component), what that rounding does to the length
    that divides every component (≤ 2⁻²⁴), and the rounding of the result (≤ 2⁻²⁵) add up to less.
    """
    monkeypatch.chdir(tmp_path)
    t = fiberlod.pattern("knit", 32)
    fiberlod.save_image("long.exr", 1.05 * t)  # an RGB EXR: tangents with coverage 1
    done = cli.run("bake", "long.exr", "-k", 2, "-o", "x.flbake", cwd=tmp_path)
    lines = [l[len("warning: ") :] for l in done.stderr.splitlines() if l.startswith("warning: ")]
    assert lines == ["long.exr: renormalised 1024 tangents (largest length error 0.0500)"]
    with pytest.warns(UserWarning) as record:
        loaded = fiberlod.load_map("long.exr")
    assert [str(w.message) for w in record] == lines
    assert np.abs(loaded - t).max() <= 2.0**-22
    with pytest.warns(UserWarning, match="renormalised 1024 tangents"):
        b = fiberlod.bake("long.exr", k=2)  # bakes what the CLI baked
    b.save("py.flbake")
    assert Path("py.flbake").read_bytes() == Path("x.flbake").read_bytes()
