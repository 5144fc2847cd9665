#!/usr/bin/env python3
"""Renders probelight scene files as direct-lighting ground truth with Mitsuba 3.

For each SCENE.toml it writes SCENE.exr (32-bit float linear RGB, the quantity the renderer's
`--out x.exr` holds) and SCENE.json (sample count, render time, noise estimate, settings) beside
it, or into --out-dir. See README.md in this folder for the mapping and how to regenerate.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from glb import ModelError, glb_to_ply
from scene import Environment, Material, Scene, SceneError, load_scene

# Two passes with different seeds: their average is the reference and their difference
# estimates its noise.
PASS_SEEDS = (1, 2)


class ReferenceError(Exception):
    """Anything that stops a reference from being made; the message says what and where."""


def relative_mse(x: np.ndarray, reference: np.ndarray) -> float:
    """mean((x - r)^2 / (r^2 + 0.01)), the same metric as probelight's src/metrics.rs."""
    return float(np.mean((x - reference) ** 2 / (reference**2 + 0.01)))


def renderer_map(probelight: Path, environment: Environment, out: Path) -> Path:
    """Has probelight write the map exactly as its renderer uses it: NaN/Inf/negative texels
    cleaned, scaled by `intensity` and rotated by `rotation_deg`, so the emitter needs neither.

    The reference must light the scene with the renderer's map, or a comparison would measure
    the cleaning rather than the rendering (see shared assets README, "Negative pixels").
    """
    command = [
        str(probelight),
        "lights",
        "--env",
        str(environment.path),
        "--intensity",
        repr(environment.intensity),
        "--rotation-deg",
        repr(environment.rotation_deg),
        "--write-map",
        str(out),
    ]
    try:
        result = subprocess.run(command, check=False, capture_output=True, text=True)
    except OSError as error:
        raise ReferenceError(
            f"{probelight}: cannot run probelight ({error.strerror}); build it with "
            "`cargo build --release` or pass --probelight BIN"
        ) from error
    if result.returncode != 0 or not out.is_file():
        raise ReferenceError(f"{' '.join(command)} failed: {result.stderr.strip()}")
    return out


def sphere_integral(mi, env_map: Path) -> list[float]:
    """sum over pixels of L(p) * dw(p): the contract's total `E` of the map over the full sphere.

    Recorded so that a test can check that the renderer's cleaned map is the one the reference
    saw (`probelight lights --hemisphere full --json` reports it as `map_integral_rgb`).
    """
    bitmap = mi.Bitmap(str(env_map)).convert(
        mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32, False
    )
    radiance = np.array(bitmap, dtype=np.float64)
    height, width, _ = radiance.shape
    theta = (np.arange(height) + 0.5) * np.pi / height
    solid_angle = (2 * np.pi / width) * (np.pi / height) * np.sin(theta)
    return [float(c) for c in np.einsum("hwc,h->c", radiance, solid_angle)]


def native_bsdf(material: Material) -> dict:
    """Maps the contract's metallic-roughness material onto Mitsuba's built-in BSDFs.

    - metallic = 0: `diffuse` (Lambertian base_color / pi), exact for the diffuse term.
    - metallic = 1: `principled` with metallic = 1, which is a GGX rough conductor with
      alpha = roughness^2 and Schlick Fresnel F0 = base_color, as the contract's specular term
      (Mitsuba's `roughconductor` would use a constant Fresnel instead of Schlick's).
    - in between: `blendbsdf` with weight = metallic of the two, i.e.
      (1 - m) * Lambert(base) + m * GGX(Schlick(base)).
    The contract's dielectric specular lobe (GGX with F0 = 0.04, weighted by
    (1 - metallic) * specular) has no built-in equivalent and is left out, so this mapping is
    exact only for materials with specular = 0 or metallic = 1 (up to masking); see README.md.
    """
    diffuse = {"type": "diffuse", "reflectance": {"type": "rgb", "value": material.base_color}}
    metal = {
        "type": "principled",
        "base_color": {"type": "rgb", "value": material.base_color},
        "metallic": 1.0,
        "roughness": material.roughness,
        "specular": 0.5,
    }
    if material.metallic <= 0.0:
        return diffuse
    if material.metallic >= 1.0:
        return metal
    return {"type": "blendbsdf", "weight": material.metallic, "diffuse": diffuse, "metal": metal}


def material_models(mi) -> dict[str, Callable[[Material], dict]]:
    """--materials: how object materials become Mitsuba BSDFs (the ground is `diffuse` in all).

    `contract` is the contract's formula exactly, as a plugin (contract_bsdf.py, which needs the
    variant set before it is imported); `native` uses Mitsuba's own BSDFs only.
    """
    import contract_bsdf

    contract_bsdf.register()
    return {"contract": contract_bsdf.scene_dict, "native": native_bsdf}


@dataclass
class Settings:
    variant: str
    spp: int
    probelight: Path
    materials: str
    bsdf: Callable[[Material], dict]


def mitsuba_scene(mi, scene: Scene, env_map: Path, work: Path, settings: Settings) -> dict:
    transform = mi.ScalarTransform4f
    cam = scene.camera
    description = {
        "type": "scene",
        "integrator": {"type": "direct", "hide_emitters": False},
        "sensor": {
            "type": "perspective",
            "fov": cam.fov_y_deg,
            "fov_axis": "y",
            "to_world": transform().look_at(origin=cam.position, target=cam.target, up=cam.up),
            "sampler": {"type": "multijitter", "sample_count": settings.spp},
            "film": {
                "type": "hdrfilm",
                "width": scene.width,
                "height": scene.height,
                "pixel_format": "rgb",
                "component_format": "float32",
                "rfilter": {"type": "box"},
            },
        },
        "environment": {
            "type": "envmap",
            # Already scaled and rotated by `probelight lights --write-map`.
            "filename": str(env_map),
        },
    }
    for index, obj in enumerate(scene.objects):
        ply = work / f"object{index}.ply"
        glb_to_ply(obj.path, ply)
        description[f"object{index}"] = {
            "type": "ply",
            "filename": str(ply),
            "face_normals": False,
            "to_world": transform()
            .translate(obj.translate)
            .rotate([0, 1, 0], obj.rotate_y_deg)
            .scale(obj.scale),
            "bsdf": settings.bsdf(obj.material),
        }
    if scene.ground is not None:
        # Mitsuba's rectangle spans [-1, 1]^2 in xy facing +z; turn it to face +y.
        ground = scene.ground
        description["ground"] = {
            "type": "rectangle",
            "to_world": transform()
            .translate([0, ground.height, 0])
            .scale(ground.size / 2)
            .rotate([1, 0, 0], -90),
            "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": ground.albedo}},
        }
    return description


def choose_variant(mi, requested: str | None) -> str:
    if requested:
        mi.set_variant(requested)
        return requested
    # The LLVM variant is many times faster but needs libLLVM >= 16 (DRJIT_LIBLLVM_PATH).
    try:
        mi.set_variant("llvm_ad_rgb")
        return "llvm_ad_rgb"
    except ImportError as error:
        print(f"warning: llvm_ad_rgb unavailable ({error}); using scalar_rgb", file=sys.stderr)
        mi.set_variant("scalar_rgb")
        return "scalar_rgb"


def render_reference(mi, settings: Settings, scene_file: Path, out_dir: Path) -> dict:
    scene = load_scene(scene_file)
    if not scene.environment.path.is_file():
        raise ReferenceError(f"{scene_file}: environment map {scene.environment.path} not found")
    for obj in scene.objects:
        if not obj.path.is_file():
            raise ReferenceError(f"{scene_file}: model {obj.path} not found")

    with tempfile.TemporaryDirectory(prefix="probelight-reference-") as tmp:
        work = Path(tmp)
        env_map = renderer_map(settings.probelight, scene.environment, work / "environment.exr")
        env_integral = sphere_integral(mi, env_map)
        loaded = mi.load_dict(mitsuba_scene(mi, scene, env_map, work, settings))
        passes = []
        start = time.perf_counter()
        for seed in PASS_SEEDS:
            image = np.array(mi.render(loaded, spp=settings.spp, seed=seed), dtype=np.float64)
            passes.append(image[:, :, :3])
        seconds = time.perf_counter() - start
        # The multijitter sampler rounds the count up to a product of two near-equal factors.
        pass_spp = int(loaded.sensors()[0].sampler().sample_count())

    reference = sum(passes) / len(passes)
    if not np.all(np.isfinite(reference)):
        raise ReferenceError(f"{scene_file}: the render has non-finite pixels")
    # Each pass deviates from the truth by independent noise of the same variance, so
    # relMSE(pass1, pass2) / 2 is one pass's noise and / 4 that of their average.
    single_pass_noise = relative_mse(passes[0], passes[1]) / 2
    name = scene_file.stem
    out_dir.mkdir(parents=True, exist_ok=True)
    mi.Bitmap(reference.astype(np.float32), mi.Bitmap.PixelFormat.RGB).write(
        str(out_dir / f"{name}.exr")
    )
    record = {
        "scene": scene_file.name,
        "reference": f"{name}.exr",
        "width": scene.width,
        "height": scene.height,
        "spp": pass_spp * len(passes),
        "passes": [{"seed": seed, "spp": pass_spp} for seed in PASS_SEEDS],
        "render_time_s": round(seconds, 1),
        "noise_rel_mse": single_pass_noise / len(passes),
        "noise_rel_mse_single_pass": single_pass_noise,
        "noise_method": "relMSE(pass1, pass2) / 2 per pass; / 4 for the stored average",
        "mean_rgb": [round(float(c), 6) for c in reference.reshape(-1, 3).mean(axis=0)],
        "mitsuba": {
            "version": mi.__version__,
            "variant": settings.variant,
            "integrator": "direct",
            "materials": settings.materials,
        },
        "environment": {
            "path": os.path.relpath(scene.environment.path, scene_file.resolve().parent),
            "intensity": scene.environment.intensity,
            "rotation_deg": scene.environment.rotation_deg,
            "cleaned_by": "probelight lights --write-map",
            "integral_rgb": [round(c, 6) for c in env_integral],
        },
    }
    (out_dir / f"{name}.json").write_text(json.dumps(record, indent=2) + "\n")
    return record


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="+", type=Path, help="probelight scene files (.toml)")
    parser.add_argument(
        "--spp", type=int, default=8192, help="samples per pixel of each of the two passes"
    )
    parser.add_argument(
        "--probelight",
        type=Path,
        default=Path("target/release/probelight"),
        help="probelight binary, used to write the cleaned environment map",
    )
    parser.add_argument("--variant", help="Mitsuba variant (default: llvm_ad_rgb, else scalar_rgb)")
    parser.add_argument(
        "--materials",
        choices=["contract", "native"],
        default="contract",
        help="contract: the contract's BSDF exactly (plugin); native: Mitsuba's BSDFs only",
    )
    parser.add_argument("--out-dir", type=Path, help="where to write (default: beside each scene)")
    args = parser.parse_args()
    if args.spp < 1:
        parser.error("--spp must be at least 1")

    import mitsuba as mi

    variant = choose_variant(mi, args.variant)
    bsdf = material_models(mi)[args.materials]
    settings = Settings(variant, args.spp, args.probelight, args.materials, bsdf)
    failed = 0
    for scene_file in args.scenes:
        try:
            record = render_reference(mi, settings, scene_file, args.out_dir or scene_file.parent)
        except (SceneError, ModelError, ReferenceError) as error:
            print(f"error: {error}", file=sys.stderr)
            failed += 1
            continue
        except RuntimeError as error:  # what Mitsuba raises for a scene it cannot load
            print(f"error: {scene_file}: Mitsuba: {error}", file=sys.stderr)
            failed += 1
            continue
        print(
            f"{scene_file.name}: {record['spp']} spp in {record['render_time_s']} s, "
            f"noise relMSE {record['noise_rel_mse']:.2e}"
        )
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
