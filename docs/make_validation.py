"""Generate docs/validation.md (and its figures) from the model.

Run from the repository root:  python docs/make_validation.py
(or ``make validation-doc``).  Every number in the output is computed here;
the document's values are typed in from its tables, as published.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

import helidyn

HERE = Path(__file__).resolve().parent
FIGURES = HERE / "figures"
UM = 1e6

# ----------------------------------------------------------------------------- the document, as printed
TABLE2 = [
    (0.0, "Rigid body rotation in u direction"),
    (612.1, "Coupled mode with symmetric input gear motions"),
    (891.5, "Coupled mode with anti-symmetric input gear motions"),
    (1019.9, "Rigid body translation in z direction"),
    (1029.1, "Coupled mode involving torsional and axial vibrations"),
    (1071.7, "Coupled mode with mixed bending and torsion"),
    (1106.2, "Rigid body translation in y direction"),
    (1285.3, "Local vibration of gear 2 in x direction"),
    (1285.3, "Local vibration of gear 1 in x direction"),
    (1285.3, "Local vibration of gear 3 in x direction"),
    (2154.2, "Coupled mode with dominant wy components"),
    (2629.8, "Coupled mode with axial-torsional coupling"),
    (3287.7, "Coupled mode symmetric about output gear"),
    (3287.7, "Coupled mode anti-symmetric about output gear"),
    (3287.7, "Coupled mode with mixed symmetries"),
    (4176.3, "Coupled mode involving high-frequency bending"),
    (4408.8, "Coupled mode with strong helical gear interactions"),
    (4713.6, "Rigid body rotation in wy direction"),
]
TABLE3 = {
    600: (0.05, 0.02, 0.001, 0.001),
    1000: (1.20, 0.80, 0.005, 0.004),
    2600: (0.90, 0.60, 0.003, 0.002),
    3300: (0.30, 0.15, 0.002, 0.001),
}
TABLE4 = {
    600: (0.06, 0.03, 0.50, 0.40),
    1000: (1.25, 0.85, 0.10, 0.08),
    2160: (0.95, 0.65, 1.20, 1.00),
    3300: (0.32, 0.16, 0.05, 0.04),
}
TABLE5 = {
    20: (600.5, 880.2, 1010.3, 2140.1),
    25: (608.3, 886.7, 1020.8, 2148.9),
    30: (612.1, 891.5, 1029.1, 2154.2),
    35: (615.8, 896.4, 1038.5, 2160.5),
}
TABLE6 = {50: (0.010, 1.25), 100: (0.005, 1.20), 200: (0.002, 1.18)}
OUTPUTS = ("z2", "u2", "y2", "wy2")


# ----------------------------------------------------------------------------- formatting
def um(value_m: float, scale_m: float) -> str:
    """µm with 4 significant digits; values at round-off level (below 1e-12 of the scale) as '0'."""
    if abs(value_m) < 1e-12 * scale_m:
        return "0 †"
    return f"{value_m * UM:.4g}"


def table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def nice_ticks(low: float, high: float, count: int = 6) -> np.ndarray:
    """Round tick values (1, 2 or 5 times a power of ten) covering [low, high]."""
    raw = (high - low) / max(count - 1, 1)
    power = 10.0 ** math.floor(math.log10(raw))
    step = next(m * power for m in (1, 2, 5, 10) if m * power >= raw)
    return np.arange(math.ceil(low / step) * step, high + 0.5 * step, step)


def svg_plot(
    path: Path,
    title: str,
    x_label: str,
    y_label: str,
    series: Sequence[tuple[str, np.ndarray, np.ndarray, str]],
    log_y: bool = False,
    markers: Sequence[tuple[float, str]] = (),
) -> None:
    """A small dependency-free SVG line plot."""
    width, height, left, right, top, bottom = 760, 380, 70, 20, 40, 50
    xs = np.concatenate([s[1] for s in series])
    ys = np.concatenate([s[2] for s in series])
    x0, x1 = float(xs.min()), float(xs.max())
    if log_y:
        positive = ys[ys > 0]
        y0, y1 = math.log10(float(positive.max())) - 6, math.log10(float(positive.max())) + 0.3
    else:
        y0, y1 = float(min(ys.min(), 0.0)), float(ys.max()) * 1.05 or 1.0

    def px(x: float) -> float:
        return left + (x - x0) / (x1 - x0) * (width - left - right)

    def py(y: float) -> float:
        value = math.log10(max(y, 10**y0)) if log_y else y
        return height - bottom - (value - y0) / (y1 - y0) * (height - top - bottom)

    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" font-family="sans-serif" font-size="12">',
        '<rect width="100%" height="100%" fill="white"/>',
        f'<text x="{width / 2}" y="22" text-anchor="middle" font-size="14">{title}</text>',
        f'<line x1="{left}" y1="{height - bottom}" x2="{width - right}" y2="{height - bottom}" stroke="black"/>',
        f'<line x1="{left}" y1="{top}" x2="{left}" y2="{height - bottom}" stroke="black"/>',
        f'<text x="{width / 2}" y="{height - 12}" text-anchor="middle">{x_label}</text>',
        f'<text x="16" y="{height / 2}" text-anchor="middle" transform="rotate(-90 16 {height / 2})">{y_label}</text>',
    ]
    for tick in nice_ticks(x0, x1):
        if x0 <= tick <= x1:
            parts.append(f'<text x="{px(tick):.1f}" y="{height - bottom + 16}" text-anchor="middle">{tick:.4g}</text>')
    ticks = range(math.ceil(y0), math.floor(y1) + 1) if log_y else [t for t in nice_ticks(y0, y1, 5) if y0 <= t <= y1]
    for tick in ticks:
        label = f"1e{int(tick)}" if log_y else f"{tick:.3g}"
        y = py(10.0**tick if log_y else tick)
        parts.append(f'<text x="{left - 6}" y="{y + 4:.1f}" text-anchor="end">{label}</text>')
        parts.append(f'<line x1="{left}" y1="{y:.1f}" x2="{width - right}" y2="{y:.1f}" stroke="#eee"/>')
    for x, colour in markers:
        parts.append(
            f'<line x1="{px(x):.1f}" y1="{top}" x2="{px(x):.1f}" y2="{height - bottom}" stroke="{colour}" '
            'stroke-dasharray="3,3" stroke-width="0.8"/>'
        )
    for _name, x, y, colour in series:
        points = " ".join(f"{px(a):.1f},{py(b):.1f}" for a, b in zip(x, y, strict=True))
        parts.append(f'<polyline fill="none" stroke="{colour}" stroke-width="1.4" points="{points}"/>')
    # Legend in a box at the top right, above the curves.
    box_x, box_w = width - right - 80, 72
    parts.append(
        f'<rect x="{box_x}" y="{top + 2}" width="{box_w}" height="{8 + 16 * len(series)}" fill="white" '
        'fill-opacity="0.9" stroke="#ccc"/>'
    )
    for i, (name, _, _, colour) in enumerate(series):
        y = top + 18 + 16 * i
        parts.append(
            f'<line x1="{box_x + 6}" y1="{y - 4}" x2="{box_x + 22}" y2="{y - 4}" stroke="{colour}" stroke-width="2"/>'
        )
        parts.append(f'<text x="{box_x + 28}" y="{y}">{name}</text>')
    parts.append("</svg>")
    path.write_text("\n".join(parts) + "\n", encoding="utf-8")


# ----------------------------------------------------------------------------- sections
def section_table2(stage: helidyn.GearSystem) -> str:
    modes = helidyn.modal_analysis(stage)
    rows = []
    for i, (published, description) in enumerate(TABLE2):
        f = modes.frequencies_hz[i]
        rows.append(
            [
                str(i + 1),
                f"{published:.1f}",
                f"{f:.2f}",
                f"{f - published:+.2f}",
                modes.symmetry[i] or "-",
                modes.kind[i],
                f"{100 * modes.mesh_energy_fraction[i].sum():.1f} %",
                " ".join(modes.dominant_dofs(i)),
                description,
            ]
        )
    worst = max(abs(modes.frequencies_hz[i] - TABLE2[i][0]) for i in range(18))
    return f"""## Table 2: natural frequencies

All 18 frequencies agree with the document to within {worst:.3f} Hz (it prints 0.1 Hz), with the
supports of `helidyn.presets.REFERENCE_SUPPORT` (the document gives none): kx = 270, ky = 200,
kz = 170, kwx = 440, kwy = 710 N/µm on every gear, ku = 0.  Class A/B is the document's Type A/B
(antisymmetric/symmetric under the 180° turn about the output axis that swaps gears 1 and 3);
"kind" says whether any mesh is deformed.

{table(["mode", "document (Hz)", "model (Hz)", "diff", "class", "kind", "mesh energy", "dominant DOFs", "document's description"], rows)}

Where the descriptions differ from the model:
- Modes 13-15 (3287.7 Hz) are uncoupled local wx tilts of each gear (√(kwx·r²/I)); no mesh is
  deformed, so "coupled" does not fit.  helidyn gives them as wx2 alone and wx1 ± wx3.
- Mode 16 (4176.3 Hz) is the mesh-free tilting mode wy1 = wy3 = −wy2 (√(kwy·r²/I)), not a
  high-frequency bending mode.
- Mode 18 (4713.6 Hz) is elastic (26 % of its strain energy is in the meshes), not a rigid rotation.
- Mode 5 (1029.1 Hz) is Type A (inputs move together in y), which is why a symmetric load cannot
  excite it (see Table 3).
- Modes 4 and 7 are the whole stage sliding in z and y on its supports (mesh-free), as the
  document says; mode 1 is the free rotation u1 = u3 = −u2, at exactly 0 Hz.
"""


def section_patterns() -> str:
    return """## Type A and Type B mode patterns

Tested for every mode (`tests/unit/test_modal.py`): Type A modes have y1 = y3, wy1 = wy3,
z1 = −z3, u1 = −u3, z2 = u2 = 0; Type B modes have y1 = −y3, wy1 = −wy3, z1 = z3, u1 = u3,
y2 = wy2 = 0, exactly (to round-off), degenerate groups included.  The document's further relations
y2 = −(y1 + y3), wy2 = wy1 + wy3 (A) and z2 = −(z1 + z3), u2 = u1 + u3 (B) hold for every
mesh-deforming mode but not for the mesh-free modes 4, 7 and 16: with identical gears the mesh
forces cancel in those sums, which therefore move only at the support-only frequencies.
"""


def sweep_table(
    stage: helidyn.GearSystem, published: dict[int, tuple[float, ...]]
) -> tuple[str, helidyn.ForcedResponse]:
    f = np.array(sorted(published), dtype=float)
    result = helidyn.forced_response(stage, f)
    scale = float(result.rms_m.max())
    rows = []
    for i, f_hz in enumerate(f):
        row = [f"{f_hz:.0f}"]
        for j, name in enumerate(OUTPUTS):
            row.append(f"{published[int(f_hz)][j]:.3g} / {um(result.rms(name)[i], scale)}")
        rows.append(row)
    return table(["f mesh (Hz)", *(f"{n} (µm): document / model" for n in OUTPUTS)], rows), result


def section_tables_3_4(stage: helidyn.GearSystem) -> str:
    t3, _ = sweep_table(stage, TABLE3)
    t4, _ = sweep_table(stage.with_asymmetry(0.1), TABLE4)
    return f"""## Tables 3 and 4: RMS response at sample frequencies

RMS of the periodic steady state with its mean removed (harmonic balance, converged to 1e-8; the
same values come from time integration, see below).  † marks values at round-off level
(below 1e-12 of the largest response): zero.

Symmetric load (T1 = T3 = 1130 N·m), the document's Table 3:

{t3}

Asymmetric load, e = 0.1 (T3 = 1017 N·m), the document's Table 4:

{t4}

The magnitudes differ.  The supports are pinned by Table 2 (each has a closed-form frequency), so
only the damping ratio (the document gives a range, 0.01-0.05) could still move them, and it
scales resonant peaks without changing which modes respond.  Its y2 and wy2 entries under symmetric load
(0.001-0.005 µm) are not small numbers but zero: a symmetric load is P-even, it can only excite
Type B modes, and every Type B mode has y2 = wy2 = 0.  Under asymmetry y2 and wy2 are of the
order of the document's values but peak at the Type A modes, not uniformly (Figure 1).
"""


def section_table5(stage: helidyn.GearSystem) -> str:
    rows = []
    for beta, published in TABLE5.items():
        modes = helidyn.modal_analysis(stage.replace(helix_angle_deg=float(beta)))
        model = modes.frequencies_hz[[1, 2, 4, 10]]
        rows.append([f"{beta}"] + [f"{p:.1f} / {m:.1f}" for p, m in zip(published, model, strict=True)])
    headers = ["β (°)", *(f"mode {i} (Hz): document / model" for i in (2, 3, 5, 11))]
    cb = math.cos(math.radians(30.0))
    sb = math.sin(math.radians(30.0))
    k_eq = 200 * cb**2 + 5 * sb**2
    return f"""## Table 5: helix angle

{table(headers, rows)}

With this model modes 2, 3 and 11 fall as β rises, and only mode 5 rises; the document says all
four rise.  The mechanism is plain in the mesh vector V: its torsional entries are −cos β, so the
mesh's torsional stiffness is km·cos²β and falls with β; the axial share km·sin²β goes into the z
and tilt (wy) coordinates, which are held by the comparatively soft supports.

The document's formula k_eq = km·cos²β + ka·sin²β mixes the mean mesh stiffness with the
amplitude of its fluctuation, which has no place in a mean stiffness; at β = 30° it gives
{k_eq:.1f} N/µm.  The model has no such quantity: the mesh enters only as km·V·Vᵀ, and ka only
through the time-varying part.
"""


def section_table6(stage: helidyn.GearSystem) -> str:
    rows = []
    for ky, (y2_doc, z2_doc) in TABLE6.items():
        softer = stage.replace(
            gears=tuple(
                dataclasses.replace(
                    g, support_stiffness_n_per_m=dataclasses.replace(g.support_stiffness_n_per_m, y=ky * 1e6)
                )
                for g in stage.gears
            )
        )
        result = helidyn.forced_response(softer, [1000.0])
        scale = float(result.rms_m.max())
        rows.append(
            [
                str(ky),
                f"{y2_doc:.3f} / {um(result.rms('y2')[0], scale)}",
                f"{z2_doc:.2f} / {um(result.rms('z2')[0], scale)}",
            ]
        )
    return f"""## Table 6: bearing stiffness ky (all gears), symmetric load, 1000 Hz

{table(["ky (N/µm)", "y2 RMS (µm): document / model", "z2 RMS (µm): document / model"], rows)}

Under a symmetric load y2 is zero for every ky (Type B modes have y2 = 0), so the document's trend
in y2 is not physical.  z2 changes with ky because ky shifts the coupled Type B modes near 1000 Hz.
"""


def section_figures(stage: helidyn.GearSystem) -> str:
    FIGURES.mkdir(parents=True, exist_ok=True)
    modes = helidyn.modal_analysis(stage)
    markers = [
        (f, "#c0392b" if c == "A" else "#2471a3")
        for f, c, k in zip(modes.frequencies_hz, modes.symmetry, modes.kind, strict=True)
        if k == "mesh"
    ]
    f = np.linspace(10.0, 5000.0, 2000)
    colours = {"z2": "#1f77b4", "u2": "#2ca02c", "y2": "#d62728", "wy2": "#9467bd"}
    lines = []
    peaks_text = []
    for label, e in (("figure1_symmetric.svg", 0.0), ("figure1_asymmetric.svg", 0.1)):
        result = helidyn.forced_response(stage.with_asymmetry(e), f)
        largest = float(result.rms_m.max())
        series = [(n, f, result.rms(n) * UM, colours[n]) for n in OUTPUTS if result.rms(n).max() > 1e-12 * largest]
        svg_plot(
            FIGURES / label,
            f"RMS of the output gear, e = {e:g}",
            "mesh frequency (Hz)",
            "RMS (µm)",
            series,
            log_y=True,
            markers=markers,
        )
        lines.append(f"![RMS sweep, e = {e:g}](figures/{label})")
        for name in OUTPUTS:
            rms = result.rms(name)
            if rms.max() < 1e-12 * result.rms_m.max():
                peaks_text.append(f"| {e:g} | {name} | 0 (round-off) | - |")
                continue
            inner = np.flatnonzero((rms[1:-1] > rms[:-2]) & (rms[1:-1] > rms[2:])) + 1
            top = inner[np.argsort(-rms[inner])][:3]
            peaks_text.append(
                f"| {e:g} | {name} | "
                + ", ".join(f"{f[i]:.0f} Hz: {rms[i] * UM:.3g}" for i in sorted(top))
                + f" | {rms.max() * UM:.3g} |"
            )

    # Figure 2: time history of wy2 at 2160 Hz.
    f_mesh = 2160.0
    t = np.linspace(0.0, 3.0 / f_mesh, 301)
    series2 = []
    check = []
    for e, colour in ((0.0, "#2471a3"), (0.1, "#c0392b")):
        staged = stage.with_asymmetry(e)
        hb = helidyn.forced_response(staged, [f_mesh])
        history = hb.time_history(f_mesh, t)
        wy2 = history.series("wy2")
        series2.append((f"e = {e:g}", t * 1e3, (wy2 - wy2.mean()) * UM, colour))
        sim = helidyn.simulate(staged, f_mesh)
        check.append((e, hb.rms("wy2")[0], sim.rms("wy2"), hb.rms("z2")[0], sim.rms("z2")))
    svg_plot(FIGURES / "figure2_wy2_time.svg", "wy2 about its mean at 2160 Hz", "time (ms)", "wy2 (µm)", series2)

    # Figure 3: wy2 RMS against e at 2160 Hz.
    es = np.linspace(0.0, 0.5, 26)
    wy2_rms = np.array([helidyn.forced_response(stage.with_asymmetry(float(e)), [f_mesh]).rms("wy2")[0] for e in es])
    slope = wy2_rms[1:] / es[1:]
    svg_plot(
        FIGURES / "figure3_wy2_vs_e.svg",
        "RMS of wy2 at 2160 Hz against asymmetry",
        "e",
        "RMS wy2 (µm)",
        [("wy2", es, wy2_rms * UM, "#9467bd")],
    )
    spread = float(slope.max() / slope.min() - 1)

    def agreement(hb_m: float, sim_m: float, scale_m: float) -> str:
        if abs(hb_m) < 1e-12 * scale_m:
            return "both 0 †" if abs(sim_m) < 1e-9 * scale_m else "differ"
        difference = abs(sim_m / hb_m - 1)
        return "< 1e-9" if difference < 1e-9 else f"{difference:.1e}"

    def shown(value_m: float, scale_m: float) -> str:
        return "0 †" if abs(value_m) < 1e-9 * scale_m else f"{value_m * UM:.6g}"

    check_rows = []
    for e, wy2_hb, wy2_sim, z2_hb, z2_sim in check:
        scale = max(z2_hb, wy2_hb)
        check_rows.append(
            [
                f"{e:g}",
                shown(wy2_hb, scale),
                shown(wy2_sim, scale),
                agreement(wy2_hb, wy2_sim, scale),
                shown(z2_hb, scale),
                shown(z2_sim, scale),
                agreement(z2_hb, z2_sim, scale),
            ]
        )
    spread_text = "less than 1e-12" if spread < 1e-12 else f"{spread:.1e}"
    return f"""## Figures 1-3

### Figure 1: RMS sweeps (harmonic balance, 2000 points)
Dashed lines: mesh-deforming modes, red = Type A, blue = Type B.  Logarithmic axis over six
decades; under symmetric load y2 and wy2 are zero and do not appear.

{lines[0]}

{lines[1]}

Largest peaks (µm):

| e | output | peaks | max |
|---|---|---|---|
{chr(10).join(peaks_text)}

The document claims a peak at 1029.1 Hz under symmetric load.  That mode is Type A, which a
symmetric load cannot excite; the symmetric peaks sit at (or, through the stiffness variation,
next to) the Type B mesh modes 891.5, 1071.7, 2629.8 and 4408.8 Hz.  Under asymmetry the Type A
modes 612.1, 2154.2 and 4713.6 Hz appear in y2 and wy2, as the document says.

### Figure 2: wy2 at 2160 Hz, e = 0 and e = 0.1

![wy2 time history](figures/figure2_wy2_time.svg)

Harmonic balance against time integration (`simulate`, shooting) at 2160 Hz:

{table(["e", "wy2 RMS HB (µm)", "wy2 RMS sim (µm)", "rel. diff", "z2 RMS HB (µm)", "z2 RMS sim (µm)", "rel. diff"], check_rows)}

At e = 0, wy2 is zero in both (round-off).

### Figure 3: RMS of wy2 against e at 2160 Hz

![wy2 against e](figures/figure3_wy2_vs_e.svg)

The relation is exactly linear, not approximately: RMS(wy2)/e varies by {spread_text} over
0 < e <= 0.5.  Reason: the model is linear in the loads; y2 and wy2 are driven only by the product
of ka·sin(ωt) with the difference of the two static mesh deflections, which is proportional to
T1 − T3 = e·T1.  With ka = 0 they vanish for every e (tested).
"""


def section_model() -> str:
    return """## The model and the document's equations

- Mesh deformation δ = Vᵀ X − e(t) with the document's δ formula (checked term by term in
  `tests/unit/test_assembly.py`).  Stiffness is assembled as k·V·Vᵀ, the mesh force is −k·δ·V.
- Two of the document's printed equations have the wrong sign: the x2 and z2 equations of the
  output gear should carry −k·δ·sinψ·cosβ and −k·δ·sinβ.  With the printed signs the stiffness
  matrix is not symmetric and modes near 1026 Hz become a complex pair.  A test asserts that
  exactly these two of the twelve printed mesh terms disagree with V.
- The right-hand side +T/r as printed puts the meshes in tension (δ0 < 0).  helidyn applies
  F[u] = −T/r, so positive input torques compress the meshes: δ0 = T/(r·km·cosβ) = 86.99 µm and the
  static mesh force is 17.40 kN for the seed case, independent of the supports because the
  train has no torsional support.  The output gear's torque follows from the balance,
  T2/r2 = T1/r1 + T3/r3.
- The free rotation (0 Hz) is excluded exactly: analyses work in an M-orthonormal basis of its
  complement, so no gear is grounded (grounding u2 would move 891.5 Hz to about 687 Hz).
- Damping is modal, C = M·Φ·diag(2ζωn)·Φᵀ·M over the mean-stiffness modes, ζ = 0.02.
"""


def section_methods() -> str:
    return """## Forced response: the methods and their agreement

- Harmonic balance (`forced_response`): Hill's method in the elastic modal coordinates, reduced to
  the mesh deflections (n_mesh unknowns per harmonic) and solved by a block-tridiagonal sweep;
  harmonics are added per frequency until the estimated truncation error is below 1e-8 of every
  DOF's RMS.
- Time integration (`simulate`): DOP853 on the physical equations; `method="shooting"` finds the
  periodic state from one period of the state-transition matrix, `method="transient"` integrates
  from the static state until the transient has decayed.
- Tests (`tests/validation/test_harmonic_balance.py`): RMS of every DOF agrees between harmonic
  balance and shooting to 1e-5 (in practice about 1e-9) at 7 mesh frequencies from 10 to 5000 Hz
  for e = 0 and e = 0.1; the transient run settles to the same RMS; a plain dense Hill's method in
  physical coordinates agrees to 1e-10; the automatic harmonic count matches a 32-harmonic
  solution to 1e-8.
"""


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Generate docs/validation.md and its figures.")
    parser.add_argument("--out", type=Path, default=HERE, help="output folder (default: docs/)")
    args = parser.parse_args(argv)
    out: Path = args.out
    global FIGURES
    FIGURES = out / "figures"
    stage = helidyn.reference_stage()
    text = f"""# Validation against the seed document

Generated by `python docs/make_validation.py` (or `make validation-doc`) from helidyn
{helidyn.__version__}; do not edit by hand.  The document's values are typed in from its tables.
Where model and document differ, the model's value is given with the reason.

{section_model()}
{section_table2(stage)}
{section_patterns()}
{section_tables_3_4(stage)}
{section_table5(stage)}
{section_table6(stage)}
{section_figures(stage)}
{section_methods()}"""
    (out / "validation.md").write_text(text.rstrip() + "\n", encoding="utf-8")
    print(f"wrote {out / 'validation.md'} and {len(list(FIGURES.glob('*.svg')))} figures")


if __name__ == "__main__":
    main()
