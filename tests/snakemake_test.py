#!/usr/bin/env python3
"""Runs a cohort through workflow/Snakefile and checks it against `hexmap batch`.

The same manifest goes through `hexmap batch`, through Snakemake on this machine (-j 2) and, with
--slurm, through Snakemake on a Slurm cluster (`snakemake --slurm`; the caller starts the cluster
and exports SLURM_CONF and USER). Every subject's exit code must be the same in each, and its
mesh.vtu and mesh.inp the same bytes.

Cohorts (every bone against the bundled IA-FEMesh proximal phalanx template, a right one):
  quick  the bundled right index proximal phalanx, and a left bone: that phalanx mirrored in x,
         marked `side=left` (batch mirrors it back with --template-side right)
  ci     the bundled right index proximal phalanx; a left bone: ../shared's OpenHands mean index
         proximal phalanx mirrored in x, `side=left`; and a bone the template cannot fit
         (../shared's ArtiSynth L1 vertebra: the run stops with exit 5 and writes no mesh)

Exit 0 when everything agrees, 1 on any difference or failure, 77 when a required tool or data
set is absent (said on stdout).
"""
import argparse
import json
import os
import shlex
import shutil
import struct
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
EXAMPLE = REPO / "examples" / "phalanx"
TEMPLATE = EXAMPLE / "1P_4Box_Gaus05Hypercube.vtk"
TEMPLATE_SURFACE = EXAMPLE / "iafemesh_1P-SC05030303R_hexmesh_boundary.stl"
SNAKEFILE = REPO / "workflow" / "Snakefile"
SKIP = 77

T0 = time.monotonic()


def say(text):
    print(f"[{time.monotonic() - T0:6.1f}s] {text}", flush=True)


class Failure(Exception):
    pass


def mirror_stl(src, dst, axis=0):
    """Writes binary STL `src` reflected in one axis, triangles reordered to keep their outward
    normals (a left bone from a right one)."""
    data = Path(src).read_bytes()
    if len(data) < 84:
        raise Failure(f"{src}: not a binary STL (shorter than its header)")
    (n,) = struct.unpack_from("<I", data, 80)
    if len(data) != 84 + 50 * n:
        raise Failure(f"{src}: not a binary STL ({len(data)} bytes for {n} triangles)")
    out = bytearray(data[:84])
    for t in range(n):
        v = list(struct.unpack_from("<12f", data, 84 + 50 * t))
        for k in range(4):  # the normal, then the three corners
            v[3 * k + axis] = -v[3 * k + axis]
        v[6:9], v[9:12] = v[9:12], v[6:9]
        out += struct.pack("<12f", *v) + data[84 + 50 * t + 48:84 + 50 * t + 50]
    Path(dst).write_bytes(bytes(out))


def run(cmd, log, timeout, cwd=None):
    """Runs cmd with stdout and stderr in `log`; returns the exit code (a timeout is a failure)."""
    with open(log, "w") as f:
        f.write("$ " + shlex.join(str(c) for c in cmd) + "\n")
        f.flush()
        try:
            return subprocess.run([str(c) for c in cmd], stdout=f, stderr=subprocess.STDOUT, cwd=cwd,
                                  timeout=timeout).returncode
        except subprocess.TimeoutExpired:
            raise Failure(f"{shlex.join(str(c) for c in cmd)}: still running after {timeout} s (log: {log})")


def tail(path, lines=40):
    text = Path(path).read_text(errors="replace").splitlines()
    return "\n".join(text[-lines:])


def commands(hexmap):
    """The subcommands `hexmap --help` lists."""
    out = subprocess.run([hexmap, "--help"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True).stdout
    listing = out.split("Subcommands:", 1)[1] if "Subcommands:" in out else ""
    return {line.split()[0] for line in listing.splitlines() if line.startswith("  ") and line.split()}


def write_cohort(cohort, work, shared):
    """Writes work/manifest.csv; returns it, the subjects expected to be meshed, and those expected to
    fail with their exit codes."""
    right = EXAMPLE / "opensim_mobl_r_index_proximal.stl"
    if cohort == "quick":
        mirror_stl(right, work / "left_index_proximal.stl")
        rows = [("right_index", str(right), "right", ""), ("left_index", "left_index_proximal.stl", "left", "")]
        meshed, failing = {"right_index", "left_index"}, {}
    else:
        phalanx = shared / "data/anatomy/phalanx/openhands_index_mean_proximal.stl"
        vertebra = shared / "data/anatomy/vertebra/artisynth_vhm_L1.stl"
        for p in (phalanx, vertebra):
            if not p.exists():
                print(f"{p} is not on this machine (../shared from the repository): skipped")
                sys.exit(SKIP)
        mirror_stl(phalanx, work / "left_openhands_index_proximal.stl")
        # The phalanx template onto a vertebra: after the morph its surface is still 3.3% of the
        # vertebra's size from it, over the default limit (2.5%): it stops at once, as a subject
        # that fails must.
        rows = [("right_index", str(right), "right", ""),
                ("left_openhands", "left_openhands_index_proximal.stl", "left", ""),
                ("nofit_l1", str(vertebra), "right", "")]
        meshed, failing = {"right_index", "left_openhands"}, {"nofit_l1": 5}
    manifest = work / "manifest.csv"
    with open(manifest, "w") as f:
        f.write("# hexmap cohort: right template, a left subject mirrored by --template-side right\n")
        f.write("subject,surface,side,options\n")
        for r in rows:
            f.write(",".join(r) + "\n")
    return manifest, meshed, failing


def exit_code(subject_dir):
    p = subject_dir / "exit_code"
    if not p.exists():
        raise Failure(f"{p}: missing")
    text = p.read_text().strip()
    try:
        return int(text)
    except ValueError:
        raise Failure(f"{p}: not an exit code: {text!r}")


def compare(reference, other, subjects, meshed, failing):
    """Checks other/subjects/* against reference/subjects/*; returns the number of files compared."""
    compared = 0
    for s in subjects:
        a, b = reference / "subjects" / s, other / "subjects" / s
        ca, cb = exit_code(a), exit_code(b)
        if ca != cb:
            raise Failure(f"{s}: exit code {ca} in {a}, {cb} in {b}")
        if s in meshed and ca not in (0, 7):
            raise Failure(f"{s}: exit code {ca}, expected a mesh (0 or 7); see {a / 'run.log'}")
        if s in failing and ca != failing[s]:
            raise Failure(f"{s}: exit code {ca}, expected {failing[s]}; see {a / 'run.log'}")
        for f in ("mesh.vtu", "mesh.inp"):
            fa, fb = a / f, b / f
            if s in failing:
                if fa.exists() or fb.exists():
                    raise Failure(f"{s}: a failed run left {f}")
                continue
            for p in (fa, fb):
                if not p.exists():
                    raise Failure(f"{p}: missing")
            if subprocess.run(["cmp", str(fa), str(fb)]).returncode != 0:
                raise Failure(f"{fa} and {fb} differ")
            compared += 1
        # A run that cannot read its inputs (exit 3, 4) writes nothing; later failures say why in run-failed.json.
        if s in failing and failing[s] not in (3, 4) and not (a / "run-failed.json").exists():
            raise Failure(f"{a / 'run-failed.json'}: missing for a failed run")
    return compared


def compare_studies(reference, other, meshed):
    """Every meshed subject's study converged in both, its reactions balance its loads, and both give the
    same figures (the same mesh and deck, solved by the same ccx); returns how many were compared."""
    for s in sorted(meshed):
        got = []
        for d in (reference, other):
            p = d / "subjects" / s / "study" / "results.json"
            if not p.exists():
                raise Failure(f"{p}: missing")
            r = json.loads(p.read_text())
            if not r.get("converged") or not r.get("balance", 1) <= 1e-3:
                raise Failure(f"{p}: not converged or not balanced: {r.get('message', '')} balance {r.get('balance')}")
            got.append((r["max_displacement_mm"], r["von_mises_MPa"]["p95"]))
        (ua, va), (ub, vb) = got
        if abs(ua - ub) > 1e-9 * max(abs(ua), 1) or abs(va - vb) > 1e-9 * max(abs(va), 1):
            raise Failure(f"{s}: the study gives {got[0]} in {reference}, {got[1]} in {other}")
        code = other / "subjects" / s / "study_exit_code"
        if code.exists() and code.read_text().strip() != "0":
            raise Failure(f"{code}: {code.read_text().strip()}, expected 0")
    return len(meshed)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hexmap", required=True, help="the hexmap binary")
    ap.add_argument("--work", required=True, help="work folder (its earlier results are replaced)")
    ap.add_argument("--cohort", choices=["quick", "ci"], default="quick")
    ap.add_argument("--shared", default=str(REPO.parent / "shared"), help="the shared data folder (ci cohort)")
    ap.add_argument("--run-options", default="--elements 2000 --no-figures",
                    help="hexmap run options for every subject")
    ap.add_argument("--slurm", action="store_true", help="also run the workflow with snakemake --slurm")
    ap.add_argument("--slurm-args", default="--default-resources slurm_partition=debug "
                    "--set-resources subject:mem_mb=1000 subject:runtime=10 population:mem_mb=1000 "
                    "population:runtime=10 study:mem_mb=1000 study:runtime=10 study_reference:mem_mb=1000 "
                    "study_reference:runtime=10 --max-status-checks-per-second 1",
                    help="extra arguments of snakemake --slurm")
    ap.add_argument("--timeout", type=int, default=900, help="seconds each stage may take")
    ap.add_argument("--manifest", help="a cohort of one's own instead of --cohort (with --template, "
                    "--template-surface, --template-side): no expectation but agreement with hexmap batch")
    ap.add_argument("--template", help="with --manifest")
    ap.add_argument("--template-surface", help="with --manifest")
    ap.add_argument("--template-side", default="right", help="with --manifest")
    ap.add_argument("-j", "--jobs", type=int, default=2, help="jobs at once (batch, local snakemake)")
    ap.add_argument("--study", help="an FE study (hexmap study) solved on every meshed subject, by batch --study and "
                    "by the workflow (config study=): each must converge with the same figures")
    a = ap.parse_args()
    global TEMPLATE, TEMPLATE_SURFACE
    if a.manifest:
        if not (a.template and a.template_surface):
            ap.error("--manifest needs --template and --template-surface")
        TEMPLATE, TEMPLATE_SURFACE = Path(a.template).resolve(), Path(a.template_surface).resolve()

    snakemake = shutil.which("snakemake")
    if not snakemake:
        print("snakemake is not installed (apt-get install snakemake): skipped")
        return SKIP
    hexmap = str(Path(a.hexmap).resolve())
    work = Path(a.work).resolve()
    try:
        available = commands(hexmap)
        if "batch" not in available:
            raise Failure(f"{hexmap}: has no `batch` command")
        population = "population" in available
        for d in ("batch", "local", "slurm", "sm-local", "sm-slurm"):
            shutil.rmtree(work / d, ignore_errors=True)
        work.mkdir(parents=True, exist_ok=True)
        if a.manifest:
            manifest, meshed, failing = Path(a.manifest).resolve(), None, None
        else:
            manifest, meshed, failing = write_cohort(a.cohort, work, Path(a.shared).resolve())
        say(f"cohort {a.manifest or a.cohort}: {manifest}")
        # Until `hexmap population` exists, batch and the workflow stop after the subjects.
        if not population:
            say(f"{hexmap} has no `population` command: batch runs with --no-population, the workflow up to "
                "the subjects (target `subjects`)")

        # hexmap batch: the reference.
        t = time.monotonic()
        log = work / "batch.log"
        rc = run([hexmap, "batch", manifest, "--template", TEMPLATE, "--template-surface", TEMPLATE_SURFACE,
                  "-o", work / "batch", "-j", str(a.jobs), "--template-side", a.template_side,
                  "--run-options", a.run_options,
                  *([] if population else ["--no-population"]),
                  *(["--study", str(Path(a.study).resolve())] if a.study else [])], log, a.timeout)
        say(f"hexmap batch: exit code {rc}, {time.monotonic() - t:.1f} s")
        plan = json.loads((work / "batch" / "plan.json").read_text())
        if meshed is None:
            # One's own cohort: what batch gave is the reference.
            codes = {s["subject"]: exit_code(work / "batch" / "subjects" / s["subject"]) for s in plan["subjects"]}
            meshed = {s for s, c in codes.items() if c in (0, 7)}
            failing = {s: c for s, c in codes.items() if c not in (0, 7)}
            say(f"hexmap batch: {len(meshed)} meshed, {len(failing)} failed {sorted(failing.items())}")
        # 0 all passed, 7 all valid with goals missed, 9 a subject failed.
        expected = {9} if failing else {0, 7}
        if a.study and not failing:
            expected |= {8}  # a study not solved: found below, subject by subject
        if rc not in expected:
            raise Failure(f"hexmap batch: exit code {rc}, expected {sorted(expected)}:\n{tail(log)}")
        subjects = sorted(meshed | set(failing))
        if sorted(s["subject"] for s in plan["subjects"]) != subjects:
            raise Failure(f"{work / 'batch' / 'plan.json'}: subjects {[s['subject'] for s in plan['subjects']]}, "
                          f"expected {subjects}")
        mirrored = sorted(s["subject"] for s in plan["subjects"] if s["mirror"])
        if not a.manifest and mirrored != sorted(s for s in subjects if s.startswith("left_")):
            raise Failure(f"{work / 'batch' / 'plan.json'}: mirrored subjects {mirrored}, expected the left ones")

        config = ["--config", f"manifest={manifest}", f"template={TEMPLATE}",
                  f"template_surface={TEMPLATE_SURFACE}", f"hexmap={hexmap}", f"batch_options={a.run_options}",
                  f"template_side={a.template_side}"]
        if a.study:
            config.append(f"study={Path(a.study).resolve()}")
        targets = [] if population else ["subjects"]
        runs = [("local", [snakemake, "-s", SNAKEFILE, "-d", work / "sm-local", "-j", str(a.jobs)])]
        if a.slurm:
            runs.append(("slurm", [snakemake, "--slurm", "-s", SNAKEFILE, "-d", work / "sm-slurm", "-j", "3",
                                   *shlex.split(a.slurm_args)]))
        files = 0
        for name, cmd in runs:
            t = time.monotonic()
            log = work / f"snakemake-{name}.log"
            rc = run([*cmd, *targets, *config, f"outdir={work / name}"], log, a.timeout)
            if rc != 0:
                raise Failure(f"snakemake ({name}) exit code {rc}:\n{tail(log)}")
            say(f"snakemake ({name}): {time.monotonic() - t:.1f} s")
            if name == "slurm":
                logs = list((work / "sm-slurm" / ".snakemake" / "slurm_logs" / "rule_subject").glob("*.log"))
                if len(logs) != len(subjects):
                    raise Failure(f"snakemake --slurm: {len(logs)} Slurm job logs of rule subject, expected "
                                  f"{len(subjects)}")
            n = compare(work / "batch", work / name, subjects, meshed, failing)
            files += n
            if a.study:
                say(f"snakemake ({name}) and hexmap batch: {compare_studies(work / 'batch', work / name, meshed)} "
                    "studies converged, balanced, with the same figures")
            say(f"snakemake ({name}) and hexmap batch: the same exit codes, {n} mesh files byte-identical")
            if population:
                for d in ("batch", name):
                    for f in ("population.csv", "population.md"):
                        if not (work / d / f).exists():
                            raise Failure(f"{work / d / f}: missing")
        if files == 0:
            raise Failure("no mesh was compared")
    except Failure as e:
        print(f"FAIL: {e}", flush=True)
        return 1
    say("OK")
    return 0


if __name__ == "__main__":
    sys.exit(main())
