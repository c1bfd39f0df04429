"""Yarn colour: ``colour=`` wherever a map is taken, coloured bakes, ``load_colour``, the built-in fabrics and ``separate``.

A red-warp / blue-weft plain weave is made from arrays: the plain pattern's tangents, each texel
coloured by the yarn it lies on (warp along v: ``|t_y| > |t_x|``). Against the command line the
comparisons are exact (same library code, float32 EXR files that round-trip bit for bit); the
accuracy checks against the exact reference state their tolerances.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import fiberlod
from conftest import REPO, Cli

RED = (0.8, 0.06, 0.04)
BLUE = (0.04, 0.1, 0.85)


def red_blue(t: np.ndarray) -> np.ndarray:
    """Linear RGB per texel: red on the warp (tangent mostly along v), blue on the weft."""
    warp = np.abs(t[..., 1]) > np.abs(t[..., 0])
    return np.where(warp[..., None], np.float32(RED), np.float32(BLUE)).astype(np.float32)


@pytest.fixture(scope="module")
def weave() -> tuple[np.ndarray, np.ndarray]:
    """A 64² plain weave (tangents with coverage) and its red-warp / blue-weft colour."""
    t = fiberlod.pattern("plain", 64, coverage=True)
    c = red_blue(t)
    # Both yarns are there, in comparable amounts.
    assert 0.3 < (c[..., 0] > 0.5).mean() < 0.7
    return t, c


# --- arrays in, colour kept -------------------------------------------------------------------


def test_coloured_bake_from_arrays(weave, tmp_path: Path) -> None:
    """``bake(t, colour=c)`` has colour, gives it back from level 0, saves and loads it; without ``colour`` it has none."""
    t, c = weave
    b = fiberlod.bake(t, k=8, colour=c)
    assert b.has_colour and b.info()["colour"] is True and "colour yes" in repr(b)
    assert np.array_equal(b.colour(), c)
    assert np.array_equal(b.tangents(coverage=True), t)
    plain = fiberlod.bake(t, k=8)
    assert not plain.has_colour and plain.colour() is None and plain.info()["colour"] is False
    # The statistics differ (colour is stored) but the tangent statistics do not.
    assert b.info()["bytes"] > plain.info()["bytes"]
    assert np.array_equal(b.directions, plain.directions)
    b.save(tmp_path / "c.flbake")
    back = fiberlod.load_bake(tmp_path / "c.flbake")
    assert back.has_colour and np.array_equal(back.colour(), c) and back.info() == b.info()
    # A bake's level 0 keeps its colour: re-baking it, or its reference, is the coloured map's.
    assert fiberlod.bake(b, k=4).has_colour
    ref = fiberlod.reference_ortho(t, "B1", 3, 8, colour=c)
    assert np.array_equal(fiberlod.reference_ortho(b, "B1", 3, 8), ref)
    assert np.array_equal(fiberlod.render_ortho(b, "reference", "B1", 3, 8), ref)
    assert not np.array_equal(fiberlod.reference_ortho(t, "B1", 3, 8), ref)
    # colour= replaces the colour a bake (or any source) brought.
    grey = np.full_like(c, 0.5)
    assert np.array_equal(fiberlod.bake(b, k=8, colour=grey).colour(), grey)


def test_colour_is_in_tt_and_d_only(weave) -> None:
    """R stays white, TT and D take the colour (``response_coloured``).

    With R off (a_r = 0) the coloured response is ``rgb`` times the uncoloured one, to float32
    rounding of the reordered products (rel. 1e-6); with TT and D off it is the uncoloured one
    exactly.
    """
    t, c = weave
    wi, wo = fiberlod.direction(150, 0), fiberlod.direction(25, 180)
    no_r = fiberlod.Material(a_r=0)
    coloured = fiberlod.texel_response(t, wi, wo, no_r, colour=c)
    np.testing.assert_allclose(coloured, c * fiberlod.texel_response(t, wi, wo, no_r), rtol=1e-6, atol=1e-12)
    r_only = fiberlod.Material(a_tt=0, a_d=0)
    assert np.array_equal(fiberlod.texel_response(t, wi, wo, r_only, colour=c), fiberlod.texel_response(t, wi, wo, r_only))
    assert fiberlod.texel_response(t, wi, wo, r_only).max() > 0  # R is there, and white
    # The LoD-0 reference is each texel's coloured response (the SAT's f64 rounding: rel. 1e-6).
    ref0 = fiberlod.reference_ortho(t, ((wi, wo)), lod=0, size=64, colour=c)
    np.testing.assert_allclose(ref0, fiberlod.texel_response(t, wi, wo, colour=c), rtol=1e-6, atol=1e-12)


def test_vmf_follows_colour_where_separate_loses_it(weave) -> None:
    """Back-lit (B1) at LoD 3, vmf's coloured render is close to the coloured exact reference and far closer than ``separate``.

    Each 8×8-texel pixel (offset by (3, 5) texels, so that it straddles weave cells and the image
    varies) mixes red warp and blue weft, which transmit differently under B1; vmf carries each
    cluster's colour, separate only the footprint's mean colour (MATH.md §6.1). Measured: vmf
    1.5e-5, separate 2.0e-3. The bounds: vmf's relative MSE below 1e-4, separate's at least 20×
    vmf's (the core's own test asks 5× summed over the eight configurations).
    """
    t, c = weave
    b = fiberlod.bake(t, **fiberlod.bake_options("vmf"), colour=c)
    assert b.suits("separate") and b.suits("vmf")
    off = (3.0, 5.0)
    ref = fiberlod.reference_ortho(t, "B1", 3, 32, offset=off, colour=c)
    vmf = fiberlod.render_ortho(b, "vmf", "B1", 3, 32, offset=off)
    sep = fiberlod.render_ortho(b, "separate", "B1", 3, 32, offset=off)
    e_vmf, e_sep = fiberlod.rel_mse(vmf, ref), fiberlod.rel_mse(sep, ref)
    assert e_vmf < 1e-4, e_vmf
    assert e_sep > 20 * e_vmf, (e_sep, e_vmf)
    # The colour shows: red and blue both lit, the image varies, and it is not the uncoloured one.
    assert ref[..., 0].mean() > 0 and ref[..., 2].mean() > 0 and ref.std(axis=(0, 1)).min() > 0
    assert fiberlod.rel_mse(fiberlod.render_ortho(fiberlod.bake(t), "vmf", "B1", 3, 32, offset=off), ref) > 100 * e_vmf
    # On an uncoloured bake, separate is vmf.
    plain = fiberlod.bake(t)
    assert np.array_equal(fiberlod.render_ortho(plain, "separate", "B1", 3, 16), fiberlod.render_ortho(plain, "vmf", "B1", 3, 16))
    # Bake.filter takes it too, at the pixel centres as render_ortho.
    x = (np.arange(32) + 0.5) * 8
    u, v = np.meshgrid((x + off[0]) / 64, (x + off[1]) / 64)
    uv = np.stack([u, v], axis=-1).astype(np.float32)
    wi, wo = fiberlod.direction(150, 0), fiberlod.direction(25, 180)
    assert np.array_equal(b.filter("separate", uv, 3.0, wi, wo), sep)


def test_names() -> None:
    """``FILTERS`` is the methods and ``separate``; ``FABRICS`` the coloured built-ins; ``separate`` bakes as vmf."""
    assert fiberlod.FILTERS == (*fiberlod.METHODS, "separate")
    assert fiberlod.METHODS == ("naive", "toksvig", "moments", "vmf-paper", "vmf")
    assert fiberlod.FABRICS == ("shot-silk", "tartan")
    assert fiberlod.bake_options("separate") == fiberlod.bake_options("vmf")


# --- sources that bring colour ---------------------------------------------------------------


def test_builtin_fabrics_bring_colour() -> None:
    """``builtin:shot-silk`` is a coloured map: crimson warps, emerald wefts; a pattern has no colour."""
    t = fiberlod.load_map("builtin:shot-silk", coverage=True)
    c = fiberlod.load_colour("builtin:shot-silk")
    assert t.shape == (256, 256, 4) and c.shape == (256, 256, 3) and c.dtype == np.float32
    assert c.min() >= 0 and c.max() <= 1
    crimson = c[..., 0] > c[..., 1]
    assert 0.2 < crimson.mean() < 0.8  # both yarns
    b = fiberlod.bake("builtin:shot-silk", k=8)
    assert b.has_colour and np.array_equal(b.colour(), c)
    assert fiberlod.load_colour("builtin:knit") is None
    assert not fiberlod.bake("builtin:plain", k=2).has_colour
    msg = 'name: \'shot-silk\' is a coloured fabric, not a procedural pattern: load_map("builtin:shot-silk")'
    with pytest.raises(ValueError) as info:
        fiberlod.pattern("shot-silk")
    assert str(info.value).startswith(msg)
    tartan = fiberlod.load_colour("builtin:tartan")
    assert tartan.shape == (512, 512, 3) and len(np.unique(tartan.reshape(-1, 3), axis=0)) >= 4


def test_wif_draft_brings_its_thread_colours() -> None:
    """A .wif draft is woven (256²) with its threads' colours: the shipped shot-silk draft as a path."""
    wif = REPO / "scenes" / "shot-silk.wif"
    t = fiberlod.load_map(wif, coverage=True)
    c = fiberlod.load_colour(wif)
    assert t.shape == (256, 256, 4) and c.shape == (256, 256, 3)
    crimson = c[..., 0] > c[..., 1]
    assert 0.2 < crimson.mean() < 0.8
    b = fiberlod.bake(str(wif), k=4)
    assert b.has_colour and np.array_equal(b.colour(), c)


def test_colour_map_beside_a_file(weave, tmp_path: Path) -> None:
    """``m.exr`` brings ``m.colour.exr`` (linear, exact) from beside it; ``m.png`` brings ``m.colour.png`` (sRGB, decoded)."""
    t, c = weave
    fiberlod.save_map(tmp_path / "m.exr", t)
    assert fiberlod.load_colour(tmp_path / "m.exr") is None
    fiberlod.save_image(tmp_path / "m.colour.exr", c)
    assert np.array_equal(fiberlod.load_colour(tmp_path / "m.exr"), c)
    assert np.array_equal(fiberlod.bake(tmp_path / "m.exr", k=4).colour(), c)
    # An 8-bit sRGB colour map: decoded with the sRGB curve (to float32 rounding).
    fiberlod.save_map(tmp_path / "p.png", t)
    fiberlod.save_image(tmp_path / "p.colour.png", c, exposure=1.0)
    s = fiberlod.to_srgb8(c, 1.0).astype(np.float64) / 255
    want = np.where(s <= 0.04045, s / 12.92, ((s + 0.055) / 1.055) ** 2.4)
    np.testing.assert_allclose(fiberlod.load_colour(tmp_path / "p.png"), want, rtol=1e-5, atol=1e-7)
    # colour= overrides the file's colour map.
    grey = np.full_like(c, 0.25)
    b = fiberlod.bake(tmp_path / "m.exr", k=4, colour=grey)
    assert np.array_equal(b.colour(), grey)
    # A colour map of another size is refused, naming the file.
    fiberlod.save_image(tmp_path / "m.colour.exr", c[:32, :32])
    with pytest.raises(ValueError, match=r"m\.colour\.exr: the colour map is 32×32 but its tangent map is 64×64"):
        fiberlod.load_colour(tmp_path / "m.exr")


# --- the command line's images ---------------------------------------------------------------


@pytest.mark.parametrize("method", ["vmf", "separate", "naive", "reference"])
def test_coloured_render_equals_cli(cli: Cli, weave, tmp_path: Path, method: str) -> None:
    """``render_ortho(t, method, colour=c)`` is ``fiberlod render-ortho m.exr`` with ``m.colour.exr`` beside it, bit for bit."""
    t, c = weave
    fiberlod.save_map(tmp_path / "m.exr", t)
    fiberlod.save_image(tmp_path / "m.colour.exr", c)
    cli.run("render-ortho", "m.exr", "--method", method, "--config", "B1", "--lod", 3, "--size", 24, "-o", "out.exr", cwd=tmp_path)
    img_cli = fiberlod.load_image(tmp_path / "out.exr")
    img = fiberlod.render_ortho(t, method, "B1", 3, 24, colour=c)
    assert np.array_equal(img, img_cli)
    assert np.array_equal(fiberlod.render_ortho(tmp_path / "m.exr", method, "B1", 3, 24), img)
    assert not np.array_equal(fiberlod.render_ortho(t, method, "B1", 3, 24), img)  # the colour is used
    if method == "reference":
        assert np.array_equal(fiberlod.reference_ortho(t, "B1", 3, 24, colour=c), img)


def test_coloured_bake_equals_cli(cli: Cli, weave, tmp_path: Path) -> None:
    """``fiberlod bake m.exr`` (colour beside it) and ``bake(t, colour=c)`` write the same .flbake, byte for byte."""
    t, c = weave
    fiberlod.save_map(tmp_path / "m.exr", t)
    fiberlod.save_image(tmp_path / "m.colour.exr", c)
    cli.run("bake", "m.exr", "-k", 6, "-o", "cli.flbake", cwd=tmp_path)
    fiberlod.bake(t, k=6, colour=c).save(tmp_path / "py.flbake")
    assert (tmp_path / "py.flbake").read_bytes() == (tmp_path / "cli.flbake").read_bytes()
    assert fiberlod.load_bake(tmp_path / "cli.flbake").has_colour


def test_builtin_fabric_render_equals_cli(cli: Cli, tmp_path: Path) -> None:
    """``render_ortho("builtin:shot-silk", "vmf")`` is ``fiberlod render-ortho builtin:shot-silk``, bit for bit."""
    cli.run("render-ortho", "builtin:shot-silk", "--method", "vmf", "--config", "B2", "--lod", 4, "--size", 16, "-k", 8, "-o", "s.exr", cwd=tmp_path)
    img = fiberlod.render_ortho("builtin:shot-silk", "vmf", "B2", 4, 16, k=8)
    assert np.array_equal(img, fiberlod.load_image(tmp_path / "s.exr"))
    assert img.max() > 0


# --- bad colour ------------------------------------------------------------------------------


def bad(fn, *args, **kwargs) -> str:
    with pytest.raises(ValueError) as info:
        fn(*args, **kwargs)
    return str(info.value)


def test_bad_colour_is_refused_naming_the_argument(weave) -> None:
    """Every entry point refuses a bad ``colour=`` before any work, naming the argument (and the texel, or both shapes)."""
    t, c = weave
    z = [0.0, 0.0, 1.0]
    calls = [
        lambda colour: fiberlod.bake(t, k=2, colour=colour),
        lambda colour: fiberlod.render_ortho(t, "vmf", "B1", 3, 4, colour=colour),
        lambda colour: fiberlod.reference_ortho(t, "B1", 3, 4, colour=colour),
        lambda colour: fiberlod.texel_response(t, z, z, colour=colour),
    ]
    over = c.copy()
    over[5, 3, 1] = 1.5
    nan = c.copy()
    nan[7, 2, 0] = np.nan
    neg = c.copy()
    neg[0, 63, 2] = -0.25
    for call in calls:
        assert bad(call, c[:32]) == "colour: shape (32, 64, 3) does not match the tangent map's (64, 64, 3) (one linear RGB colour per texel)"
        assert bad(call, c[..., :2]) == "colour: expected linear RGB of shape (H, W, 3), got shape (64, 64, 2)"
        assert bad(call, over) == "colour: texel (3, 5): channel G is 1.5, not in [0, 1] (linear RGB)"
        assert bad(call, nan) == "colour: texel (2, 7): channel R is NaN, not in [0, 1] (linear RGB)"
        assert bad(call, neg) == "colour: texel (63, 0): channel B is -0.25, not in [0, 1] (linear RGB)"
        assert bad(call, [["red"]]).startswith("colour: cannot be read as a float32 array")
    # With a Bake, render_ortho would not re-bake: colour= is refused, saying what to do.
    b = fiberlod.bake(t, k=2)
    assert bad(fiberlod.render_ortho, b, "vmf", colour=c).startswith("colour: a Bake keeps the colour it was baked with")
    assert bad(fiberlod.load_colour, c).startswith("path: expected a path")
