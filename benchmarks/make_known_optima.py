"""Regenerate ``instances/known_optima/``: instances with optima certified by two exact methods.

Every instance is rebuilt from its generator and seed (:func:`build`), solved by
the MILP and by the native branch-and-bound (:func:`milp_topo.experiments.certify.certify`),
and written only if both proved optimality and agree within 1e-9 relative.  The
file carries ``"known_optimum": {"objective": ..., "certified_by": ["milp",
"bnb"]}`` (the objective is the evaluator's cost of the branch-and-bound's tree,
which is deterministic) and ``"generator"``: everything :func:`build` needs to
make the same instance again.

Run from the repository root::

    python benchmarks/make_known_optima.py            # rewrite the whole set
    python benchmarks/make_known_optima.py --check    # rebuild and compare, write nothing
    python benchmarks/make_known_optima.py --only traffic_   # only the files whose name holds this

    python benchmarks/make_known_optima.py --min-n 20  # only the specs with n >= 20

The set covers n = 3..14, h_max in 1, 3, 10 and unlimited, paper-style dense
flows, sparse flows, integer rates with many ties, several roots of the same
instance, OCST benchmark requirement matrices, and degree limits on the traffic
patterns robot teams produce (``make_instance``: uniform, hotspot, teams) at
n = 10-14 (issue 24); and n = 20-100 (issue 29, :data:`TRAFFIC_LARGE`): uniform,
hotspot, teams, mixed and gravity traffic, h_max 1, 3 and 10, team budgets and
degree limits at n = 20-40.  Files written since issue 29 also record the versions
and each method's seconds (``known_optimum.certified_with``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "instances" / "known_optima"
OCST_DIR = ROOT.parent / "shared" / "benchmarks" / "ocst"
RTOL = 1e-9
# (traffic, n, seed, h_max, degree limit): make_instance's patterns with every robot limited (issue 24)
TRAFFIC_DEGREE = (
    ("hotspot", 10, 80, 3, 2),
    ("hotspot", 11, 83, 10, 4),
    ("teams", 12, 84, 3, 3),
    ("teams", 13, 87, 3, 4),
    ("hotspot", 13, 61, 3, 3),
    ("uniform", 13, 60, 3, 3),  # no tree meets the limits
    ("teams", 14, 62, 3, 3),
    ("hotspot", 14, 64, 10, 4),
    ("uniform", 14, 88, 3, 3),
)

# (traffic, n, seed, h_max, limits): make_instance's patterns at n = 20-100 (issue 29).  Each
# was certified by both methods (certify, --time-limit 120 per method, 2 cores); the specs that
# were tried and not certified within that limit (the bnb's own search did not finish; the MILP
# alone proved every one) are kept out: teams n30 s212 h10, mixed n30 s218 h10, hotspot n30 s222
# h10 T8, uniform n30 s230 h10 T6, uniform n60 s236 h3 T10.
TRAFFIC_LARGE: tuple[tuple[str, int, int, int, dict[str, int]], ...] = (
    # h_max 1, up to n = 100
    ("uniform", 40, 202, 1, {}),
    ("hotspot", 60, 223, 1, {}),
    ("teams", 80, 216, 1, {}),
    ("uniform", 100, 205, 1, {}),
    ("hotspot", 100, 206, 1, {}),
    ("mixed", 100, 207, 1, {}),
    # h_max 3, up to n = 100
    ("uniform", 20, 201, 3, {}),
    ("teams", 30, 225, 3, {}),
    ("mixed", 40, 224, 3, {}),
    ("gravity", 40, 237, 3, {}),
    ("teams", 50, 215, 3, {}),
    ("uniform", 60, 208, 3, {}),
    ("hotspot", 60, 209, 3, {}),
    ("mixed", 80, 214, 3, {}),
    ("uniform", 100, 213, 3, {}),
    ("hotspot", 100, 210, 3, {}),
    # h_max 10, n = 20-50
    ("hotspot", 20, 203, 10, {}),
    ("teams", 20, 226, 10, {}),
    ("mixed", 20, 227, 10, {}),
    ("uniform", 30, 211, 10, {}),
    ("hotspot", 30, 228, 10, {}),
    ("uniform", 50, 217, 10, {}),
    # degree limits (PROBLEM.md section 9)
    ("uniform", 20, 220, 3, {"default_max_degree": 4}),
    ("hotspot", 20, 229, 3, {"default_max_degree": 4}),
    ("teams", 20, 232, 3, {"default_max_degree": 3}),
    ("hotspot", 25, 219, 3, {"default_max_degree": 3}),
    ("mixed", 30, 234, 3, {"default_max_degree": 4}),
    ("hotspot", 40, 235, 1, {"default_max_degree": 3}),
    # h_max 3, n = 30-40, every robot limited (issue 24, item 4), one with no tree
    ("uniform", 30, 247, 3, {"default_max_degree": 3}),
    ("hotspot", 30, 242, 3, {"default_max_degree": 3}),
    ("teams", 40, 243, 3, {"default_max_degree": 3}),  # no tree: robot 4 keeps 4 links (the bnb once offered Gi)
    ("uniform", 40, 244, 3, {"default_max_degree": 4}),
    # team budgets (max_total_hops), and both limits
    ("hotspot", 20, 239, 10, {"max_total_hops": 4}),
    ("hotspot", 25, 231, 10, {"max_total_hops": 5}),
    ("teams", 25, 221, 3, {"max_total_hops": 6}),
    ("uniform", 30, 238, 3, {"max_total_hops": 6}),
    ("teams", 40, 240, 1, {"max_total_hops": 5}),
    ("mixed", 20, 204, 3, {"max_total_hops": 5, "default_max_degree": 4}),
    ("uniform", 25, 233, 3, {"max_total_hops": 4, "default_max_degree": 4}),
)


def specs() -> Iterator[dict[str, Any]]:
    """The generator specs of the set, in a fixed order."""
    # Paper-style (PROBLEM.md section 8): every n and every h_max once.  Seed 100 + n,
    # except n = 11: seed 111 with h_max 10 takes the MILP 20-25 s (the branch-and-bound
    # 0.5 s), too long for the regression test that re-solves the set on every CI run.
    for n in range(3, 13):
        for hmax in (1, 3, 10, None):
            yield {"kind": "paper", "n": n, "seed": 211 if n == 11 else 100 + n, "hmax": hmax}
    # Several roots of one instance (the generator draws one; the others are overrides).
    for n, seed, hmax in ((6, 1, 3), (9, 2, 10), (11, 3, 3)):
        for root in (0, n // 2, n - 1):
            yield {"kind": "paper", "n": n, "seed": seed, "hmax": hmax, "root": root}
    # Sparse flows (many pairs without traffic), some unlimited budgets.
    for n, seed, hmax, density in (
        (5, 1, 2, 0.3),
        (7, 2, 3, 0.25),
        (8, 3, 10, 0.4),
        (9, 4, None, 0.3),
        (10, 5, 3, 0.2),
        (12, 6, 1, 0.3),
        (12, 7, 10, 0.15),
    ):
        yield {
            "kind": "random",
            "n": n,
            "seed": seed,
            "hmax": hmax,
            "density": density,
            "integer_rates": False,
            "unlimited_share": 0.25,
        }
    # Integer rates in {1, 2, 3}: ties between trees are common.
    for n, seed, hmax, density in (
        (4, 8, 3, 1.0),
        (6, 9, 1, 1.0),
        (7, 10, 10, 0.5),
        (8, 11, None, 1.0),
        (10, 12, 3, 0.6),
        (11, 13, 10, 0.8),
    ):
        yield {
            "kind": "random",
            "n": n,
            "seed": seed,
            "hmax": hmax,
            "density": density,
            "integer_rates": True,
            "unlimited_share": 0.0,
        }
    # OCST benchmark requirements on a random initial tree.
    for file, hmax, seed in (
        ("Berry_6.txt", 1, 1),
        ("Berry_6.txt", 3, 2),
        ("Berry_6.txt", None, 3),
        ("Palmer_6.txt", 1, 4),
        ("Palmer_6.txt", 10, 5),
        ("Palmer_12.txt", 3, 6),
        ("Raidl_10.txt", 10, 7),
    ):
        yield {"kind": "ocst", "file": file, "seed": seed, "hmax": hmax}
    # PROBLEM.md section 9: a team movement budget (max_total_hops), degree limits, both.
    for n, seed, hmax, team in (
        (5, 21, 3, 1),
        (6, 22, 10, 2),
        (7, 23, 10, 3),
        (8, 24, 3, 2),
        (9, 25, 10, 4),
        (10, 26, 10, 5),
        (11, 27, 3, 3),
        (12, 28, 10, 6),
        (7, 29, None, 0),
        (9, 30, None, 5),
    ):
        yield {"kind": "paper", "n": n, "seed": seed, "hmax": hmax, "limits": {"max_total_hops": team}}
    for n, seed, hmax, degree in (
        (5, 31, 10, 2),
        (6, 32, 10, 2),
        (7, 33, 3, 3),
        (8, 34, 10, 3),
        (9, 35, 10, 3),
        (10, 36, 3, 3),
        (11, 37, 10, 4),
        (12, 38, 10, 3),
        (8, 39, 10, 2),
        (10, 40, 3, 3),
    ):
        yield {"kind": "paper", "n": n, "seed": seed, "hmax": hmax, "limits": {"default_max_degree": degree}}
    for n, seed, hmax, team, degree in (
        (5, 41, 10, 2, 2),
        (6, 42, 10, 3, 3),
        (7, 43, 10, 2, 3),
        (8, 44, 3, 3, 3),
        (9, 45, 10, 4, 3),
        (10, 46, 10, 6, 4),
        (11, 47, 3, 3, 3),
        (12, 48, 10, 5, 3),
        (9, 49, None, 8, 2),
        (12, 50, 3, 10, 3),
    ):
        yield {
            "kind": "paper",
            "n": n,
            "seed": seed,
            "hmax": hmax,
            "limits": {"max_total_hops": team, "default_max_degree": degree},
        }
    # Integer rates with ties under both limits, and a degree limit on the root alone.
    for n, seed, hmax, team, degree in ((7, 51, 3, 3, 3), (9, 52, 10, 4, 3), (10, 53, None, 6, 3)):
        yield {
            "kind": "random",
            "n": n,
            "seed": seed,
            "hmax": hmax,
            "density": 0.6,
            "integer_rates": True,
            "unlimited_share": 0.0,
            "limits": {"max_total_hops": team, "default_max_degree": degree},
        }
    for n, seed, hmax in ((8, 54, 10), (10, 55, None)):
        yield {"kind": "paper", "n": n, "seed": seed, "hmax": hmax, "limits": {"max_degree": {"root": 2}}}
    # Degree limits at n = 10-14 on the traffic patterns of milp-topo generate (issue 24; the default
    # command proves each in seconds, the MILP alone and the branch-and-bound within certify's limit).
    for traffic, n, seed, hmax, degree in TRAFFIC_DEGREE:
        yield {
            "kind": "traffic",
            "traffic": traffic,
            "n": n,
            "seed": seed,
            "hmax": hmax,
            "limits": {"default_max_degree": degree},
        }
    # No tree meets the limits: proven infeasible by both exact methods.
    for n, seed, hmax, degree in ((6, 56, 3, 1), (7, 57, 1, 2), (8, 58, 0, 2)):
        yield {"kind": "paper", "n": n, "seed": seed, "hmax": hmax, "limits": {"default_max_degree": degree}}
    # n = 20-100 on the traffic patterns of milp-topo generate (issue 29).
    for traffic, n, seed, hmax, limits in TRAFFIC_LARGE:
        spec: dict[str, Any] = {"kind": "traffic", "traffic": traffic, "n": n, "seed": seed, "hmax": hmax}
        if limits:
            spec["limits"] = dict(limits)
        yield spec


def file_name(spec: dict[str, Any]) -> str:
    """A file name that says what the instance is."""
    h = "inf" if spec["hmax"] is None else str(spec["hmax"])
    if spec["kind"] == "ocst":
        return f"ocst_{Path(spec['file']).stem}_s{spec['seed']}_h{h}.json"
    kind = f"traffic_{spec['traffic']}" if spec["kind"] == "traffic" else spec["kind"]
    stem = f"{kind}_n{spec['n']:02d}_s{spec['seed']}_h{h}"
    if spec["kind"] == "random":
        stem += f"_d{spec['density']:g}" + ("_int" if spec["integer_rates"] else "")
    if "root" in spec:
        stem += f"_r{spec['root']}"
    limits = spec.get("limits", {})
    if "max_total_hops" in limits:
        stem += f"_T{limits['max_total_hops']}"
    if "default_max_degree" in limits:
        stem += f"_D{limits['default_max_degree']}"
    if "max_degree" in limits:
        stem += "_Droot" + "".join(str(v) for v in limits["max_degree"].values())
    return stem + ".json"


def build(spec: dict[str, Any]):
    """The instance a spec describes, with ``generator`` set to the spec."""
    from milp_topo.core.instance.instance import read_ocst
    from milp_topo.generators.paper_instances import paper_instance, random_instance
    from milp_topo.generators.patterns import make_instance

    kind = spec["kind"]
    if kind == "paper":
        inst = paper_instance(spec["n"], spec["seed"], spec["hmax"])
    elif kind == "random":
        inst = random_instance(
            spec["n"],
            spec["seed"],
            hmax=spec["hmax"],
            density=spec["density"],
            integer_rates=spec["integer_rates"],
            unlimited_share=spec["unlimited_share"],
        )
    elif kind == "ocst":
        inst = read_ocst(OCST_DIR / spec["file"], root="random", hmax=spec["hmax"], seed=spec["seed"])
    elif kind == "traffic":
        inst = make_instance(spec["traffic"], spec["n"], seed=spec["seed"], hmax=spec["hmax"])
    else:
        raise ValueError(f"unknown generator kind {kind!r}")
    if "root" in spec:
        inst = inst.with_root(spec["root"])
    limits = dict(spec.get("limits", {}))
    if "max_degree" in limits:  # {"root": d}: a limit on the instance's root alone
        limits["max_degree"] = {inst.root: limits["max_degree"]["root"]}
    if limits:
        inst = inst.with_limits(**limits)
    name = Path(file_name(spec)).stem
    return dataclasses.replace(inst, name=name, meta={"generator": dict(spec)})


def _provenance(cert, args: argparse.Namespace) -> dict[str, Any]:
    """How a file was certified: the versions, certify's limit and workers, each method's wall seconds."""
    import subprocess
    from importlib.metadata import version

    import milp_topo

    try:  # the revision the methods ran at (None outside a git checkout)
        rev = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        rev = None
    return {
        "milp_topo": milp_topo.__version__,
        "revision": rev,
        "highspy": version("highspy"),
        "python": sys.version.split()[0],
        "time_limit": args.time_limit,
        "workers": args.workers,
        "seconds": {name: round(run.seconds, 2) for name, run in cert.runs.items()},
    }


def main(argv: list[str] | None = None) -> int:
    from milp_topo.experiments.certify import Verdict, certify

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="rebuild and compare with the files; write nothing")
    parser.add_argument("--time-limit", type=float, default=300.0, help="seconds per method and instance")
    parser.add_argument("--only", help="certify and write only the files whose name contains this (no stale removal)")
    parser.add_argument(
        "--min-n", type=int, default=None, metavar="N", help="only the specs with n >= N (no stale removal)"
    )
    parser.add_argument(
        "--workers", type=int, choices=(1, 2), default=2, help="certify's workers: 2 runs both methods at once"
    )
    args = parser.parse_args(argv)
    partial = args.only is not None or args.min_n is not None
    OUT.mkdir(parents=True, exist_ok=True)
    wanted: set[str] = set()
    failures = tried = 0
    for spec in specs():
        name = file_name(spec)
        wanted.add(name)
        if args.only is not None and args.only not in name:
            continue
        if args.min_n is not None and spec.get("n", 0) < args.min_n:  # OCST specs (no "n") are small
            continue
        tried += 1
        inst = build(spec)
        t0 = time.perf_counter()
        cert = certify(inst, time_limit=args.time_limit, workers=args.workers)
        secs = time.perf_counter() - t0
        if cert.verdict != Verdict.CERTIFIED:
            failures += 1
            print(f"{name}: {cert.verdict}: {cert.reason} -- not written", file=sys.stderr)
            continue
        if not cert.bnb.has_tree:  # both proved that no tree meets the limits
            known = {
                "status": "infeasible",
                "objective": None,
                "certified_by": ["milp", "bnb"],
                "certified_with": _provenance(cert, args),
            }
            if args.check:
                old = json.loads((OUT / name).read_text())["known_optimum"] if (OUT / name).exists() else {}
                ok = old.get("status") == "infeasible"
                failures += not ok
                print(f"{name}: {'ok' if ok else 'CHANGED'} infeasible  {secs:.2f} s")
            else:
                dataclasses.replace(inst, meta={**inst.meta, "known_optimum": known}).to_json(OUT / name)
                print(f"{name}: n={inst.n} proven infeasible  {secs:.2f} s")
            continue
        objective = cert.bnb.objective
        path = OUT / name
        if args.check:
            if not path.exists():
                print(f"{name}: missing", file=sys.stderr)
                failures += 1
                continue
            old = json.loads(path.read_text())["known_optimum"]["objective"]
            ok = abs(old - objective) <= RTOL * max(abs(old), abs(objective))
            failures += not ok
            print(f"{name}: {'ok' if ok else 'CHANGED'} {objective!r} (file {old!r})  {secs:.2f} s")
            continue
        known = {"objective": objective, "certified_by": ["milp", "bnb"], "certified_with": _provenance(cert, args)}
        inst = dataclasses.replace(inst, meta={**inst.meta, "known_optimum": known})
        inst.to_json(path)
        print(f"{name}: n={inst.n} objective {objective:.12g} (initial {cert.bnb.initial_objective:.6g})  {secs:.2f} s")
    if not args.check and not partial:
        for stale in sorted(OUT.glob("*.json")):
            if stale.name not in wanted:
                stale.unlink()
                print(f"removed stale {stale.name}")
    print(f"{tried - failures} of {tried} instances certified", file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
