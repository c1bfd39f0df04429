"""fiberlod: far-field fiber BCSDF filtering of tangent maps, on numpy arrays.

After "Real-Time Far-Field BCSDF Filtering" (Wei & Song 2025). Every function
wraps the Rust library ``fiberlod`` and gives what the ``fiberlod`` command
line gives for the same arguments: the same images, value for value, and the
same numbers. The walkthrough is ``docs/python.md`` in the repository.

Conventions
-----------
- **Tangent maps** are float32 arrays of shape ``(H, W, 3)``: unit fibre
  tangents in the map's (T, B, N) frame (x along u to the right, y along v
  down, z the surface normal), row ``y`` first (``t[y, x]``). Shape
  ``(H, W, 4)`` adds the **coverage** in the fourth channel (1 on a yarn,
  0 in a gap), the layout of the map's EXR file. ``pattern`` and
  ``load_map`` return ``(H, W, 3)`` unless asked for ``coverage=True``;
  everything that takes a map takes either shape (``(H, W, 3)`` meaning
  coverage 1 everywhere), a .png/.exr path, or ``"builtin:knit"``
  (``plain``, ``twill``, ``satin``).
- **Yarn colour** is float32 ``(H, W, 3)`` linear RGB in [0, 1], one per
  texel: ``colour=`` wherever a map is taken (it replaces any colour the
  source brought). A map file ``m.png`` brings ``m.colour.png`` (sRGB) or
  ``m.colour.exr`` (linear) from beside it; ``"builtin:shot-silk"`` and
  ``"builtin:tartan"`` (``FABRICS``) are coloured; ``load_colour`` reads a
  source's colour. TT and D take the colour, R stays white.
- **Images** are float32 ``(H, W, 3)`` linear RGB radiance under unit
  irradiance.
- **Directions** ``wi`` (towards the light) and ``wo`` (towards the camera)
  are unit 3-vectors in the map's frame; ``direction(theta, phi)`` makes one
  from degrees. The standard light/view configurations are ``CONFIGS``.
- **Errors**: ``ValueError`` for a bad argument or a file whose contents are
  wrong, ``OSError`` (``FileNotFoundError``, ...) for a file that cannot be
  read or written, each with the command line's message, naming the
  argument where the command line names its flag.
- **Determinism**: every seed is an explicit argument (default 1, as on the
  command line); the same arguments give the same arrays, bit for bit.
"""

from ._fiberlod import (
    CONFIGS,
    DEFAULT_PPD,
    FABRICS,
    FILTERS,
    K_MAX,
    METHODS,
    PATTERNS,
    PRESETS,
    Bake,
    Material,
    __version__,
    bake,
    bake_options,
    direction,
    exposure_for,
    flip,
    load_bake,
    load_colour,
    load_image,
    load_map,
    mse,
    pattern,
    reference_ortho,
    rel_mse,
    render_ortho,
    save_image,
    save_map,
    texel_response,
    to_srgb8,
)

__all__ = [
    "CONFIGS",
    "DEFAULT_PPD",
    "FABRICS",
    "FILTERS",
    "K_MAX",
    "METHODS",
    "PATTERNS",
    "PRESETS",
    "Bake",
    "Material",
    "__version__",
    "bake",
    "bake_options",
    "direction",
    "exposure_for",
    "flip",
    "load_bake",
    "load_colour",
    "load_image",
    "load_map",
    "mse",
    "pattern",
    "reference_ortho",
    "rel_mse",
    "render_ortho",
    "save_image",
    "save_map",
    "texel_response",
    "to_srgb8",
]
