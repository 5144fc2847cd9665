#!/usr/bin/env python3
"""Mitsuba 3's time against error on probelight's reference scenes, for the accuracy report.

Renders each SCENE.toml (as tools/reference/render_reference.py does, with the same BSDFs and
map) at increasing samples per pixel, times each render and compares it with the stored
SCENE.exr beside it. Writes CSV `scene,spp,seconds,rel_mse`, the input of
`probelight bench --accuracy --mitsuba-csv FILE`, which reports the time Mitsuba needs to reach
the renderer's error.

Times are wall-clock seconds of `mi.render` alone, warm: the scene is loaded and the kernels are
compiled by an untimed render first, and each sample count is rendered twice and the faster
time kept (Dr.Jit compiles again for a new sample count). Scene loading is left out, as the
renderer's upload is left out of its frame time. Run it on the machine the renderer was timed on.
"""

from __future__ import annotations

import argparse
import csv
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent / "reference"))
from glb import ModelError
from render_reference import (
    ReferenceError,
    Settings,
    choose_variant,
    material_models,
    mitsuba_scene,
    relative_mse,
    renderer_map,
)

from scene import SceneError, load_scene


def sweep(
    mi, settings: Settings, scene_file: Path, spps: list[int]
) -> list[tuple[int, float, float]]:
    """(spp, seconds, relMSE against SCENE.exr) for each sample count."""
    reference_file = scene_file.with_suffix(".exr")
    if not reference_file.is_file():
        raise ReferenceError(f"{scene_file}: no reference {reference_file.name} beside it")
    reference = np.array(mi.Bitmap(str(reference_file)), dtype=np.float64)[:, :, :3]
    scene = load_scene(scene_file)
    results = []
    with tempfile.TemporaryDirectory(prefix="probelight-mitsuba-") as tmp:
        work = Path(tmp)
        env_map = renderer_map(settings.probelight, scene.environment, work / "environment.exr")
        loaded = mi.load_dict(mitsuba_scene(mi, scene, env_map, work, settings))
        np.array(mi.render(loaded, spp=1, seed=0))  # loads and compiles; not timed
        for spp in spps:
            best = None
            for repeat in range(2):
                start = time.perf_counter()
                image = np.array(
                    mi.render(loaded, spp=spp, seed=1 + 2 * spp + repeat), dtype=np.float64
                )
                seconds = time.perf_counter() - start
                if best is None or seconds < best[0]:
                    best = (seconds, image[:, :, :3])
            seconds, image = best
            # The multijitter sampler rounds the count up to a product of two near-equal factors.
            actual_spp = int(loaded.sensors()[0].sampler().sample_count())
            results.append((actual_spp, seconds, relative_mse(image, reference)))
            print(
                f"{scene_file.stem}: {actual_spp} spp, {seconds:.3f} s, relMSE {results[-1][2]:.5f}",
                file=sys.stderr,
            )
    return results


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "scenes", nargs="+", type=Path, help="reference scene files (.toml, with .exr beside)"
    )
    parser.add_argument(
        "--spp",
        type=lambda s: [int(v) for v in s.split(",")],
        default=[1, 2, 4, 8, 16, 32, 64, 128, 256],
        help="comma-separated samples per pixel (default: 1,2,4,...,256)",
    )
    parser.add_argument("--out", type=Path, required=True, help="CSV file to write")
    parser.add_argument(
        "--probelight",
        type=Path,
        default=Path("target/debug/probelight"),
        help="probelight binary, used to write the cleaned environment map",
    )
    parser.add_argument("--variant", help="Mitsuba variant (default: llvm_ad_rgb, else scalar_rgb)")
    args = parser.parse_args()
    if not args.spp or min(args.spp) < 1:
        parser.error("--spp needs positive sample counts")

    import mitsuba as mi

    variant = choose_variant(mi, args.variant)
    settings = Settings(variant, 1, args.probelight, "contract", material_models(mi)["contract"])
    rows = []
    failed = 0
    for scene_file in args.scenes:
        try:
            rows += [
                (scene_file.stem, *r) for r in sweep(mi, settings, scene_file, sorted(args.spp))
            ]
        except (SceneError, ModelError, ReferenceError) as error:
            print(f"error: {error}", file=sys.stderr)
            failed += 1
    with args.out.open("w", newline="") as out:
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(["scene", "spp", "seconds", "rel_mse"])
        writer.writerows(
            (scene, spp, f"{seconds:.4f}", f"{error:.6e}") for scene, spp, seconds, error in rows
        )
    print(
        f"wrote {args.out} ({len(rows)} renders, Mitsuba {mi.__version__} {variant})",
        file=sys.stderr,
    )
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
