"""The ``helidyn`` command line.

Every sub-command reads a system (``--system FILE``, ``-`` for standard input,
or ``--preset NAME``), optionally applies a torque asymmetry, runs one analysis
and prints either a readable table (engineering units) or JSON (SI units, the
same shapes as the REST API).  Bad input gives one line on standard error and
exit status 2.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import sys
import time
from collections.abc import Sequence
from typing import Any, TextIO

import numpy as np

from . import __version__
from .backlash import DEFAULT_STEPS_PER_PERIOD, NonlinearSweep, nonlinear_sweep
from .errors import HelidynError, ModelError
from .modal import modal_analysis
from .presets import PRESETS, preset
from .response import (
    DEFAULT_OUTPUTS,
    ForcedResponse,
    default_outputs,
    forced_response,
    linear_frequencies,
    static_response,
)
from .simulate import simulate
from .stability import floquet_stability
from .studies import campbell, study
from .system import GearSystem

__all__ = ["main"]

_UM = 1e6  # m -> µm


class _ProgressBar:
    """A one-line progress bar on a terminal's standard error; silent otherwise."""

    def __init__(self, label: str, stream: TextIO | None = None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.label = label
        self.started = time.monotonic()

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled or total <= 0:
            return
        width = 30
        filled = int(width * done / total)
        elapsed = time.monotonic() - self.started
        self.stream.write(f"\r{self.label} [{'#' * filled}{'.' * (width - filled)}] {done}/{total} {elapsed:5.1f}s")
        if done >= total:
            self.stream.write("\n")
        self.stream.flush()


# --------------------------------------------------------------------------- inputs
def _load_system(args: argparse.Namespace) -> GearSystem:
    if getattr(args, "system", None) and getattr(args, "preset", None):
        raise ModelError("give either --system or --preset, not both", field="system", value=args.system)
    if getattr(args, "system", None):
        system = GearSystem.from_json(sys.stdin.read()) if args.system == "-" else GearSystem.load(args.system)
    else:
        system = preset(getattr(args, "preset", None) or "reference")
    asymmetry = getattr(args, "asymmetry", None)
    if asymmetry is not None:
        system = system.with_asymmetry(asymmetry)
    return system


def _float_list(text: str, name: str) -> list[float]:
    try:
        values = [float(item) for item in text.split(",") if item.strip()]
    except ValueError:
        raise ModelError(f"{name} must be comma-separated numbers, got {text!r}", field=name, value=text) from None
    if not values:
        raise ModelError(f"{name} must list at least one number", field=name, value=text)
    return values


def _outputs(text: str | None, system: GearSystem, default: Sequence[str]) -> list[str]:
    names = [name.strip() for name in text.split(",") if name.strip()] if text else list(default)
    for name in names:
        system.dof_index(name)
    return names


def _print_json(data: Any, out: TextIO) -> None:
    json.dump(data, out, indent=None, separators=(",", ":"), allow_nan=False)
    out.write("\n")


# --------------------------------------------------------------------------- commands
def _cmd_preset(args: argparse.Namespace, out: TextIO) -> None:
    if args.list:
        for name, build in PRESETS.items():
            out.write(f"{name:<14} {(build.__doc__ or '').strip().splitlines()[0]}\n")
        return
    out.write(preset(args.name).to_json() + "\n")


def _cmd_modes(args: argparse.Namespace, out: TextIO) -> None:
    system = _load_system(args)
    result = modal_analysis(system)
    if args.json:
        _print_json(result.to_dict(), out)
        return
    out.write(f"{system.name}: {len(system.gears)} gears, {len(system.meshes)} meshes, {system.n_dof} DOF\n")
    out.write(result.table() + "\n")


def _sweep_frequencies(args: argparse.Namespace) -> np.ndarray:
    if args.frequencies:
        return np.array(_float_list(args.frequencies, "frequencies"))
    try:
        return linear_frequencies(args.f_min, args.f_max, args.points)
    except ModelError as error:
        flag = {"f_min_hz": "--f-min", "f_max_hz": "--f-max", "n_points": "--points"}.get(error.field or "", "")
        raise ModelError(f"{flag}: {error}", field=error.field, value=error.value) from None


def _local_peaks(values: np.ndarray, count: int = 3) -> list[int]:
    """Indices of the largest local maxima (endpoints included)."""
    padded = np.concatenate([[-np.inf], values, [-np.inf]])
    peaks = np.flatnonzero((padded[1:-1] > padded[:-2]) & (padded[1:-1] >= padded[2:]))
    return sorted(peaks[np.argsort(-values[peaks])][:count].tolist(), key=lambda i: -values[i])


def sweep_summary(result: ForcedResponse, outputs: Sequence[str]) -> str:
    """A readable summary: per output the largest resonance peaks, in µm."""
    f = result.frequency_hz
    lines = [
        f"sweep {f.min():g}-{f.max():g} Hz, {f.size} points, "
        f"harmonics {result.harmonics.min()}-{result.harmonics.max()}",
        f"{'output':>7}  {'max RMS (µm)':>12}  at (Hz)   other peaks (Hz: µm)",
    ]
    for name in outputs:
        rms = result.rms(name)
        peaks = _local_peaks(rms)
        if rms.max() <= 1e-9 * max(float(result.rms_m.max()), 1e-300):
            lines.append(f"{name:>7}  {rms.max() * _UM:>12.3g}  (vanishes to round-off)")
            continue
        top, rest = peaks[0], peaks[1:]
        others = ", ".join(f"{f[i]:.0f}: {rms[i] * _UM:.3g}" for i in rest)
        lines.append(f"{name:>7}  {rms[top] * _UM:>12.4g}  {f[top]:>7.1f}   {others}")
    for i, mesh in enumerate(result.mesh_names):
        factor = result.dynamic_factor[:, i]
        if np.all(np.isnan(factor)):
            continue
        j = int(np.nanargmax(factor))
        lines.append(f"mesh {mesh}: max dynamic factor {factor[j]:.4f} at {f[j]:.1f} Hz")
    return "\n".join(lines)


def _write_sweep_csv(result: ForcedResponse, outputs: Sequence[str], stream: TextIO) -> None:
    writer = csv.writer(stream)
    header = ["frequency_hz", *(f"rms_{name}_m" for name in outputs)]
    header += [f"dynamic_factor_{m}" for m in result.mesh_names]
    header += [f"dte_rms_{m}_m" for m in result.mesh_names]
    writer.writerow(header)
    columns = [result.frequency_hz, *(result.rms(name) for name in outputs)]
    columns += [result.dynamic_factor[:, i] for i in range(len(result.mesh_names))]
    columns += [result.dte_rms_m[:, i] for i in range(len(result.mesh_names))]
    for row in zip(*columns, strict=True):
        writer.writerow([repr(float(v)) for v in row])


def _cmd_sweep(args: argparse.Namespace, out: TextIO) -> None:
    system = _load_system(args)
    outputs = _outputs(args.outputs, system, default_outputs(system))
    frequencies = _sweep_frequencies(args)
    bar = _ProgressBar("sweep") if frequencies.size >= 20000 else None
    result = forced_response(system, frequencies, harmonics=args.harmonics, progress=bar)
    if args.csv:
        if args.csv == "-":
            _write_sweep_csv(result, outputs, out)
            return
        buffer = io.StringIO()
        _write_sweep_csv(result, outputs, buffer)
        try:
            with open(args.csv, "w", encoding="utf-8", newline="") as handle:
                handle.write(buffer.getvalue())
        except OSError as error:
            raise ModelError(f"cannot write {args.csv!r}: {error.strerror}", field="csv", value=args.csv) from None
        out.write(f"wrote {frequencies.size} rows to {args.csv}\n")
        return
    if args.json:
        _print_json(result.to_dict(outputs), out)
        return
    out.write(sweep_summary(result, outputs) + "\n")


def _runs(mask: np.ndarray, f: np.ndarray) -> str:
    """Contiguous runs of ``mask`` as frequency ranges: ``"2290-2386 Hz, 3100 Hz"``."""
    parts = []
    i = 0
    while i < mask.size:
        if not mask[i]:
            i += 1
            continue
        j = i
        while j + 1 < mask.size and mask[j + 1]:
            j += 1
        parts.append(f"{f[i]:.1f}" if i == j else f"{f[i]:.1f}-{f[j]:.1f}")
        i = j + 1
    return ", ".join(parts) + " Hz" if parts else "none"


def _motion_mark(multiple: int, stable: bool) -> str:
    if multiple == 0:
        return "NP"
    if multiple > 1:
        return f"P{multiple}"
    return "" if stable else "U"


#: RMS values below this fraction of the largest are round-off (y2 and wy2 under a symmetric load).
_ROUND_OFF = 1e-9
#: The branches differ where their RMS differ by more than this fraction of the larger (as NonlinearSweep.hysteresis).
_HYSTERESIS_RTOL = 0.05


def branches_differ(result: NonlinearSweep, name: str) -> np.ndarray:
    """Where the up and down RMS of ``name`` differ by more than 5 % of the larger, per frequency.

    Like :meth:`NonlinearSweep.hysteresis`, but values at round-off (below 1e-9 of the largest RMS of
    any DOF) never count, so an output that vanishes by symmetry shows no hysteresis.
    """
    up, down = result.rms(name, "up"), result.rms(name, "down")
    floor = _ROUND_OFF * max(float(b.rms_m.max()) for b in result.branches.values())
    larger = np.maximum(np.maximum(up, down), floor)
    return np.asarray((np.abs(up - down) > _HYSTERESIS_RTOL * larger) & (np.maximum(up, down) > floor))


def backlash_table(result: NonlinearSweep, outputs: Sequence[str]) -> str:
    """A readable table of a nonlinear sweep: per frequency and branch the RMS (µm), the time with the
    teeth apart (%) and the dynamic factor per mesh, marks for hysteresis and motion that is not period-1,
    then a summary per mesh."""
    f = result.frequency_hz
    names = list(result.branches)
    branches = [result.branches[name] for name in names]
    meshes = result.mesh_names
    both = len(names) == 2
    differ = {name: branches_differ(result, name) for name in outputs} if both else {}
    differs = np.zeros(f.size, dtype=bool)
    for mask in differ.values():
        differs |= mask
    floor = _ROUND_OFF * max(float(b.rms_m.max()) for b in branches) * _UM

    # column groups: (title, width of one branch's cell, values per branch, format)
    groups: list[tuple[str, int, list[np.ndarray], str]] = []
    for name in outputs:
        i = result.system.dof_index(name)
        groups.append((f"{name} (µm)", 9, [b.rms_m[:, i] * _UM for b in branches], ".4g"))
    for k, mesh in enumerate(meshes):
        groups.append((f"apart {mesh} (%)", 6, [100 * b.loss_of_contact_fraction[:, k] for b in branches], ".1f"))
    for k, mesh in enumerate(meshes):
        groups.append((f"DF {mesh}", 6, [b.dynamic_factor[:, k] for b in branches], ".3f"))
    widths = [max(w, -(-(len(title) + 1) // len(names)) - 1) for title, w, _, _ in groups]

    def cell(value: float, fmt: str) -> str:
        if not np.isfinite(value):
            return "-"
        if fmt == ".4g" and abs(value) <= floor:
            return "≈0"
        return format(value, fmt)

    backlash = sorted({m.backlash_m for m in result.system.meshes})
    if len(backlash) == 1:
        gap = f"{backlash[0] * _UM:g} µm on every mesh"
    else:
        gap = ", ".join(
            f"{mesh} {m.backlash_m * _UM:g} µm" for mesh, m in zip(meshes, result.system.meshes, strict=True)
        )
    forces = ", ".join(f"{mesh} {v / 1e3:.4g} kN" for mesh, v in zip(meshes, result.static_mesh_force_n, strict=True))
    lines = [
        f"nonlinear sweep with backlash, {result.system.name}: {f.size} mesh frequencies {f.min():g}-{f.max():g} Hz, "
        f"{' and '.join(names)}, {result.steps_per_period} steps per period",
        f"backlash {gap} · static mesh force {forces}",
    ]
    if max(backlash) == 0:
        lines.append("no mesh has backlash: this is the linear model (set --backlash-um)")
    lines.append("")
    top = f"{'':>8}"
    sub = f"{'f (Hz)':>8}"
    for (title, _, _, _), w in zip(groups, widths, strict=True):
        span = len(names) * (w + 1)
        top += "  " + title.center(span - 1) + " "
        sub += "  " + " ".join(f"{name:>{w}}" for name in names) + " "
    lines += [top.rstrip(), sub + "  marks"]
    for j in range(f.size):
        row = f"{f[j]:>8.1f}"
        for (_, _, values, fmt), w in zip(groups, widths, strict=True):
            row += "  " + " ".join(f"{cell(float(v[j]), fmt):>{w}}" for v in values) + " "
        marks = ["H"] if differs[j] else []
        for name, b in zip(names, branches, strict=True):
            mark = _motion_mark(int(b.period_multiple[j]), bool(b.stable[j]))
            if mark:
                marks.append(f"{name}:{mark}")
        lines.append((row + "  " + " ".join(marks)).rstrip())
    lines.append("")
    for name, mask in differ.items():
        lines.append(f"up and down differ (> 5 %) in {name}: {_runs(mask, f)}")
    for k, mesh in enumerate(meshes):
        parts = []
        for name, b in zip(names, branches, strict=True):
            apart = b.loss_of_contact_fraction[:, k]
            j = int(np.argmax(apart))
            text = (
                f"teeth apart up to {100 * apart[j]:.1f} % of the time at {f[j]:.1f} Hz"
                if apart[j] > 0
                else "never apart"
            )
            factor = b.dynamic_factor[:, k]
            if np.any(np.isfinite(factor)):
                text += f", max DF {np.nanmax(factor):.3f}"
            parts.append(f"{name}: {text}")
        lines.append(f"mesh {mesh}: " + "; ".join(parts))
    for name, b in zip(names, branches, strict=True):
        odd = (b.period_multiple != 1) | ~b.stable
        if odd.any():
            lines.append(f"{name}: not period-1 (or unstable) at {_runs(odd, f)}")
    lines.append(
        "marks: H = up and down differ by > 5 % (hysteresis); NP = not periodic; Pk = periodic over k mesh "
        "periods; U = unstable; ≈0 = below 1e-9 of the largest RMS (round-off)"
    )
    return "\n".join(lines)


def _cmd_backlash(args: argparse.Namespace, out: TextIO) -> None:
    system = _load_system(args)
    if args.backlash_um is not None:
        if not (np.isfinite(args.backlash_um) and args.backlash_um >= 0):
            raise ModelError(
                f"--backlash-um must be a number >= 0, got {args.backlash_um:g}",
                field="backlash_m",
                value=args.backlash_um,
            )
        system = system.with_meshes(backlash_m=args.backlash_um / _UM)
    outputs = _outputs(args.outputs, system, default_outputs(system))
    frequencies = _sweep_frequencies(args)
    directions = ("up", "down") if args.direction == "both" else (args.direction,)
    result = nonlinear_sweep(
        system,
        frequencies,
        directions=directions,
        steps_per_period=args.steps_per_period,
        progress=_ProgressBar("backlash"),
    )
    if args.json:
        _print_json(result.to_dict(outputs), out)
        return
    out.write(backlash_table(result, outputs) + "\n")


def _cmd_static(args: argparse.Namespace, out: TextIO) -> None:
    system = _load_system(args)
    result = static_response(system)
    if args.json:
        _print_json(result.to_dict(), out)
        return
    for name, torque in result.torques_nm.items():
        out.write(f"gear {name}: torque {torque:.1f} N·m\n")
    for i, mesh in enumerate(result.mesh_names):
        out.write(
            f"mesh {mesh}: deflection {result.mesh_deflection_m[i] * _UM:.3f} µm, "
            f"force {result.mesh_force_n[i] / 1e3:.3f} kN\n"
        )


def _cmd_simulate(args: argparse.Namespace, out: TextIO) -> None:
    system = _load_system(args)
    outputs = _outputs(args.outputs, system, default_outputs(system))
    history = simulate(
        system,
        args.f_mesh,
        periods=args.periods,
        method=args.method,
        samples_per_period=args.samples,
        progress=_ProgressBar(args.method),
    )
    if args.json:
        _print_json(history.to_dict(outputs), out)
        return
    out.write(f"{args.method} at {args.f_mesh:g} Hz, {history.t_s.size} samples over {history.t_s[-1]:.4g} s\n")
    for name in outputs:
        out.write(f"{name:>5}: RMS {history.rms(name) * _UM:.6g} µm\n")


def _cmd_stability(args: argparse.Namespace, out: TextIO) -> None:
    system = _load_system(args)
    frequencies = _sweep_frequencies(args)
    ratios = _float_list(args.ka_ratios, "ka-ratios")
    result = floquet_stability(system, frequencies, ratios, steps_per_period=args.steps)
    if args.json:
        data = result.to_dict()
        _print_json({key: data[key] for key in ("frequency_hz", "ka_over_km", "spectral_radius", "tongues")}, out)
        return
    f = result.frequency_hz
    out.write(f"Floquet stability, {f.size} mesh frequencies {f.min():g}-{f.max():g} Hz\n")
    for row, ratio in enumerate(result.ka_over_km):
        worst = int(np.argmax(result.spectral_radius[row]))
        out.write(
            f"ka/km = {ratio:g}: max spectral radius {result.spectral_radius[row, worst]:.6f} at {f[worst]:.1f} Hz\n"
        )
    tongues = result.tongues()
    if not tongues:
        out.write("stable everywhere on this grid\n")
    for tongue in tongues:
        out.write(
            f"  unstable at ka/km = {tongue.ka_over_km:g}: {tongue.f_low_hz:.1f}-{tongue.f_high_hz:.1f} Hz, "
            f"ρ <= {tongue.max_spectral_radius:.4f}, near {tongue.origin} = {tongue.origin_frequency_hz:.1f} Hz\n"
        )


def _cmd_study(args: argparse.Namespace, out: TextIO) -> None:
    system = _load_system(args)
    values = _float_list(args.values, "values")
    analyses = [a.strip() for a in args.analyses.split(",") if a.strip()]
    outputs = _outputs(args.outputs, system, default_outputs(system))
    frequencies = _sweep_frequencies(args) if "peaks" in analyses else None
    result = study(system, args.parameter, values, analyses=analyses, frequencies_hz=frequencies, outputs=outputs)
    if args.json:
        _print_json(result.to_dict(), out)
        return
    mesh_modes = [i for i, kind in enumerate(result.kind[0]) if kind == "mesh"]
    header = f"{args.parameter:>24}  " + "  ".join(
        f"mode {i + 1:>2} ({result.symmetry[0][i] or '-'})" for i in mesh_modes
    )
    out.write("frequencies (Hz) of the mesh modes, tracked by MAC\n" + header + "\n")
    for row, value in enumerate(result.values):
        out.write(f"{value:>24.6g}  " + "  ".join(f"{result.frequencies_hz[row, i]:>12.1f}" for i in mesh_modes) + "\n")
    if result.peak_rms_m:
        out.write("\npeak RMS (µm) and where (Hz)\n")
        for row, value in enumerate(result.values):
            cells = "  ".join(
                f"{name} {result.peak_rms_m[name][row] * _UM:.4g} @ {result.peak_frequency_hz[name][row]:.0f}"
                for name in outputs
            )
            out.write(f"{value:>24.6g}  {cells}\n")


def _cmd_campbell(args: argparse.Namespace, out: TextIO) -> None:
    system = _load_system(args)
    orders = [int(k) for k in _float_list(args.orders, "orders")]
    diagram = campbell(system, args.speed_min, args.speed_max, orders=orders)
    if args.json:
        _print_json(diagram.to_dict(), out)
        return
    out.write(f"crossings over {args.speed_min:g}-{args.speed_max:g} rpm (input speed), most excited first\n")
    out.write(
        f"{'source':>10} {'order':>5} {'rpm':>9} {'f (Hz)':>9} {'mode':>4} {'class':>5} {'kind':<7} "
        f"{'mesh E':>7}  excitation\n"
    )
    for c in diagram.crossings[: args.top]:
        out.write(
            f"{c.source:>10} {c.order:>5} {c.speed_rpm:>9.0f} {c.frequency_hz:>9.1f} {c.mode_index + 1:>4} "
            f"{c.symmetry or '-':>5} {c.kind:<7} {100 * c.mesh_energy_fraction:>6.1f}%  {c.excitation_n:.4g} N\n"
        )


def _cmd_demo(args: argparse.Namespace, out: TextIO) -> None:
    system = preset("reference")
    out.write(f"helidyn {__version__}: the reference stage (seed document, Table 1)\n\n")
    out.write(modal_analysis(system).table() + "\n\n")
    frequencies = np.linspace(10.0, 5000.0, 500)
    for asymmetry in (0.0, 0.1):
        out.write(f"torque asymmetry e = {asymmetry:g}\n")
        result = forced_response(system.with_asymmetry(asymmetry), frequencies)
        out.write(sweep_summary(result, DEFAULT_OUTPUTS) + "\n\n")


def _cmd_serve(args: argparse.Namespace, out: TextIO) -> None:
    try:
        from helidyn_app.server import serve
    except ImportError as error:
        raise ModelError(
            f"the web service needs the 'web' extra (pip install 'helidyn[web]'): {error}", field="serve", value=None
        ) from None
    if args.scheduler and args.executor == "local":
        raise ModelError("--scheduler needs --executor dask", field="scheduler", value=args.scheduler)
    serve(args.host, args.port, executor=args.executor, scheduler=args.scheduler)


def _cmd_batch(args: argparse.Namespace, out: TextIO) -> None:
    from .batch import run_batch_command

    if args.scheduler and args.executor == "local":
        raise ModelError("--scheduler needs --executor dask", field="scheduler", value=args.scheduler)
    run_batch_command(
        args.spec,
        args.out,
        args.executor or "local",
        args.scheduler,
        args.workers,
        out,
        sys.stderr,
        progress=_ProgressBar("batch"),
    )


# --------------------------------------------------------------------------- parser
def _add_system_arguments(parser: argparse.ArgumentParser, asymmetry: bool = True) -> None:
    parser.add_argument("--system", metavar="FILE", help="system JSON file ('-' for standard input)")
    parser.add_argument("--preset", metavar="NAME", help=f"a preset instead of a file ({', '.join(PRESETS)})")
    if asymmetry:
        parser.add_argument(
            "--asymmetry", type=float, metavar="E", help="torque asymmetry e: second input gets (1-e) x the first's"
        )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="helidyn", description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--version", action="version", version=f"helidyn {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = commands.add_parser("preset", help="print a preset system as JSON")
    p.add_argument("name", nargs="?", default="reference", help="preset name (default: reference)")
    p.add_argument("--list", action="store_true", help="list the presets")
    p.set_defaults(run=_cmd_preset)

    p = commands.add_parser("modes", help="natural frequencies and mode classification")
    _add_system_arguments(p)
    p.add_argument("--json", action="store_true", help="JSON output (SI units)")
    p.set_defaults(run=_cmd_modes)

    p = commands.add_parser("sweep", help="RMS response over a mesh-frequency sweep (harmonic balance)")
    _add_system_arguments(p)
    p.add_argument("--f-min", type=float, default=10.0, help="lowest mesh frequency, Hz (default 10)")
    p.add_argument("--f-max", type=float, default=5000.0, help="highest mesh frequency, Hz (default 5000)")
    p.add_argument("--points", type=int, default=500, help="number of frequencies (default 500)")
    p.add_argument("--frequencies", metavar="F1,F2,...", help="explicit mesh frequencies, Hz")
    p.add_argument("--outputs", metavar="DOFS", help="comma-separated DOF names (default z2,u2,y2,wy2)")
    p.add_argument("--harmonics", type=int, help="fixed harmonic count (default: automatic to 1e-8)")
    group = p.add_mutually_exclusive_group()
    group.add_argument("--json", action="store_true", help="JSON output (SI units)")
    group.add_argument("--csv", metavar="FILE", help="write a CSV ('-' for standard output)")
    p.set_defaults(run=_cmd_sweep)

    p = commands.add_parser(
        "backlash", help="sweep with tooth separation and backlash: up/down branches, loss of contact"
    )
    _add_system_arguments(p)
    p.add_argument("--backlash-um", type=float, metavar="B", help="backlash on every mesh, µm (default: the file's)")
    p.add_argument("--f-min", type=float, default=10.0, help="lowest mesh frequency, Hz (default 10)")
    p.add_argument("--f-max", type=float, default=5000.0, help="highest mesh frequency, Hz (default 5000)")
    p.add_argument("--points", type=int, default=50, help="number of frequencies (default 50)")
    p.add_argument("--frequencies", metavar="F1,F2,...", help="explicit mesh frequencies, Hz")
    p.add_argument(
        "--direction", choices=("up", "down", "both"), default="both", help="sweep direction(s) (default both)"
    )
    p.add_argument("--outputs", metavar="DOFS", help="comma-separated DOF names (default z2,u2,y2,wy2)")
    p.add_argument(
        "--steps-per-period",
        type=int,
        default=DEFAULT_STEPS_PER_PERIOD,
        metavar="N",
        help=f"integration steps per mesh period, 16..4096 (default {DEFAULT_STEPS_PER_PERIOD})",
    )
    p.add_argument("--json", action="store_true", help="JSON output (SI units)")
    p.set_defaults(run=_cmd_backlash)

    p = commands.add_parser("static", help="static mesh deflections and forces")
    _add_system_arguments(p)
    p.add_argument("--json", action="store_true", help="JSON output (SI units)")
    p.set_defaults(run=_cmd_static)

    p = commands.add_parser("simulate", help="time integration at one mesh frequency")
    _add_system_arguments(p)
    p.add_argument("--f-mesh", type=float, required=True, help="mesh frequency, Hz")
    p.add_argument("--periods", type=int, help="periods to return (transient: from t = 0)")
    p.add_argument("--method", choices=("shooting", "transient"), default="shooting")
    p.add_argument("--samples", type=int, default=64, help="samples per mesh period (default 64)")
    p.add_argument("--outputs", metavar="DOFS", help="comma-separated DOF names")
    p.add_argument("--json", action="store_true", help="JSON output (SI units)")
    p.set_defaults(run=_cmd_simulate)

    p = commands.add_parser("stability", help="Floquet stability map over mesh frequency and ka/km")
    _add_system_arguments(p)
    p.add_argument("--f-min", type=float, default=100.0, help="lowest mesh frequency, Hz (default 100)")
    p.add_argument("--f-max", type=float, default=10000.0, help="highest mesh frequency, Hz (default 10000)")
    p.add_argument("--points", type=int, default=400, help="number of frequencies (default 400)")
    p.add_argument("--frequencies", metavar="F1,F2,...", help="explicit mesh frequencies, Hz")
    p.add_argument("--ka-ratios", required=True, metavar="R1,R2,...", help="values of ka/km in [0, 1]")
    p.add_argument("--steps", type=int, default=32, help="least integration steps per period (default 32)")
    p.add_argument("--json", action="store_true", help="JSON output")
    p.set_defaults(run=_cmd_stability)

    p = commands.add_parser("study", help="vary one parameter: modes tracked by MAC, response peaks")
    _add_system_arguments(p)
    p.add_argument("--parameter", required=True, help="e.g. helix_angle_deg, asymmetry, support_stiffness_n_per_m.y")
    p.add_argument("--values", required=True, metavar="V1,V2,...", help="parameter values, in order")
    p.add_argument("--analyses", default="modes", help="modes and/or peaks (default modes)")
    p.add_argument("--f-min", type=float, default=10.0, help="sweep for peaks: lowest mesh frequency, Hz")
    p.add_argument("--f-max", type=float, default=5000.0, help="sweep for peaks: highest mesh frequency, Hz")
    p.add_argument("--points", type=int, default=500, help="sweep for peaks: number of frequencies")
    p.add_argument("--frequencies", metavar="F1,F2,...", help="sweep for peaks: explicit mesh frequencies")
    p.add_argument("--outputs", metavar="DOFS", help="DOFs for peaks (default z2,u2,y2,wy2)")
    p.add_argument("--json", action="store_true", help="JSON output")
    p.set_defaults(run=_cmd_study)

    p = commands.add_parser("campbell", help="Campbell diagram: mesh and shaft orders against the modes")
    _add_system_arguments(p)
    p.add_argument("--speed-min", type=float, default=100.0, help="lowest input speed, rpm (default 100)")
    p.add_argument("--speed-max", type=float, default=8000.0, help="highest input speed, rpm (default 8000)")
    p.add_argument("--orders", default="1,2,3", help="mesh orders (default 1,2,3)")
    p.add_argument("--top", type=int, default=15, help="crossings to list (default 15)")
    p.add_argument("--json", action="store_true", help="JSON output")
    p.set_defaults(run=_cmd_campbell)

    p = commands.add_parser("serve", help="start the web app: REST API, docs, dashboard")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1, loopback only)")
    p.add_argument("--port", type=int, default=8000, help="port (default 8000)")
    p.add_argument("--executor", choices=("local", "dask"), help="batch jobs: local process pool (default) or dask")
    p.add_argument("--scheduler", metavar="ADDR", help="dask scheduler address (tcp://host:port); none: a LocalCluster")
    p.set_defaults(run=_cmd_serve)

    p = commands.add_parser("batch", help="run a batch job spec (JSON) without a server; CSV results")
    p.add_argument("spec", metavar="SPEC.json", help="job spec file ('-' for standard input)")
    p.add_argument(
        "--out", metavar="FILE", help="results file: CSV, or JSON if it ends in .json (default: CSV on stdout)"
    )
    p.add_argument("--executor", choices=("local", "dask"), help="local process pool (default) or dask")
    p.add_argument("--scheduler", metavar="ADDR", help="dask scheduler address (tcp://host:port); none: a LocalCluster")
    p.add_argument("--workers", type=int, help="local processes or LocalCluster workers (default: one per CPU)")
    p.set_defaults(run=_cmd_batch)

    p = commands.add_parser("demo", help="mode table and sweep summary of the reference stage")
    p.set_defaults(run=_cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        args.run(args, sys.stdout)
    except HelidynError as error:
        sys.stderr.write(f"helidyn: error: {error}\n")
        return 2
    except BrokenPipeError:
        return 0
    except KeyboardInterrupt:
        sys.stderr.write("helidyn: interrupted\n")
        return 130
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
