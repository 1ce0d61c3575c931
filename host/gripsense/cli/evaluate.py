"""CLI: `gripsense eval perception`, the held-out suite from an independent ray caster (gripsense.evaluation)."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from gripsense.errors import InputError


def _list(text: str | None) -> tuple[str, ...] | None:
    if not text:
        return None
    return tuple(w.strip() for w in text.replace(" ", ",").split(",") if w.strip())


def _noise(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in _list(text) or ())
    except ValueError:
        raise InputError(f"--noise {text!r}: give depth noise levels in mm, comma-separated, e.g. 1,2") from None
    if not values:
        raise InputError("--noise: give at least one noise level in mm, e.g. 1,2")
    return values


def _setup(p: argparse.ArgumentParser) -> None:
    from gripsense.evaluation.suite import FAMILIES, SPECIAL_FAMILIES

    p.add_argument("--noise", default="1,2", help="depth noise levels, mm RMS at 0.45 m, comma-separated (default 1,2)")
    p.add_argument("--placements", type=int, default=3, help="random placements per object (default 3)")
    p.add_argument("--seed", type=int, default=0, help="the suite's seed (placements, camera, sensor)")
    p.add_argument("--grasp-model", metavar="PATH|pca", default=None,
                   help="grasp model under test (default: the shipped one); PCA is always run beside it")
    p.add_argument("--mask", choices=("segmenter", "detector"), default="segmenter",
                   help="segmenter: the product's default depth segmenter; detector: the true mask with a ring "
                        "spilling onto the table, as a detector gives")
    p.add_argument("--families", metavar="F,...",
                   help=f"families to run (default all): {', '.join(FAMILIES + SPECIAL_FAMILIES)}")
    p.add_argument("--objects", metavar="NAME,...", help="only these objects (see the objects in gripsense.evaluation.suite)")
    p.add_argument("--json", action="store_true", help="print the results as one JSON object")
    p.add_argument("--out", metavar="DIR", help="write table.txt, results.json and scenes.csv (appended per scene)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")


def _run(args) -> int:
    from gripsense.evaluation import report
    from gripsense.evaluation.run import EvalConfig, run_suite, summarise

    config = EvalConfig(noise_mm=_noise(args.noise), placements=args.placements, seed=args.seed,
                        grasp_model=args.grasp_model, mask=args.mask, families=_list(args.families),
                        objects=_list(args.objects))
    model_name = _model_name(args.grasp_model)
    meta = {"seed": args.seed, "placements": args.placements, "noise_mm": list(config.noise_mm), "mask": args.mask,
            "grasp_model": model_name, "families": list(config.families) if config.families else "all",
            "objects": list(config.objects) if config.objects else "all"}
    out = Path(args.out) if args.out else None
    scene_csv = report.SceneCsv(out / "scenes.csv") if out else None
    done: list = []
    t0 = time.perf_counter()

    def progress(line: str) -> None:
        if not args.quiet:
            print(f"gripsense: {line}", file=sys.stderr, flush=True)

    def finish(results, final: bool):
        summary = summarise(results, config.noise_mm)
        renders = sorted(r.times_s["render"] for r in results if "render" in r.times_s)
        scene_times = [r.times_s.get("scene", 0.0) for r in results]
        timing = {"total": round(time.perf_counter() - t0, 2), "scenes": len(results),
                  "render_per_frame_median": round(renders[len(renders) // 2], 4) if renders else None,
                  "render_per_frame_mean": round(sum(renders) / len(renders), 4) if renders else None,
                  "per_scene_mean": round(sum(scene_times) / len(scene_times), 3) if scene_times else None,
                  "complete": final}
        names = list(dict.fromkeys(r.scene.target.spec.name for r in results))
        obj = report.report_object(summary, {**meta, "scenes": len(results)}, timing, names)
        return report.format_table(summary, meta), obj

    def on_result(r, k, n):
        done.append(r)
        if scene_csv is not None:
            scene_csv.write(r.row())
            if k % 10 == 0 or k == n:
                report.write_outputs(out, *finish(done, k == n))

    progress("computing the suite's ground truth and rendering; the first scenes are slower")
    try:
        _, results = run_suite(config, progress=progress, on_result=on_result)
    finally:
        if scene_csv is not None:
            scene_csv.close()
    table, obj = finish(results, True)
    if out is not None:
        report.write_outputs(out, table, obj)
        progress(f"wrote {out}/table.txt, results.json and scenes.csv")
    if args.json:
        print(json.dumps(obj, indent=2))
    else:
        print(table)
    progress(f"{len(results)} scenes in {obj['timing_s']['total']:.1f} s "
             f"(render {obj['timing_s']['render_per_frame_median']} s per frame, median)")
    return 0


def _model_name(model) -> str:
    if model is not None:
        return str(model)
    from gripsense.grasp.predict import resolve_model

    network = resolve_model(None)
    return "pca (no checkpoint)" if network is None else f"default ({Path(str(network.path)).name})"


def register(commands) -> None:
    commands.add("eval perception", "judge perception and grasps on a held-out suite from an independent ray caster "
                 "(vacuum right, jaw right by physical criteria, PCA beside the network)", _run, _setup)
