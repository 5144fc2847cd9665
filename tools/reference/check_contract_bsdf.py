#!/usr/bin/env python3
"""Checks the `probelight_contract` BSDF plugin (contract_bsdf.py) before it makes references.

For several materials and incident angles it estimates the directional albedo two ways, from
the plugin's importance-sampled weights and from `eval` at uniformly sampled directions; they
agree only if `sample`, `eval` and `pdf` are consistent. It also checks that `pdf` returns the
density `sample` reported, that `specular = 0` leaves exactly Lambert, and that a metal matches Mitsuba's `principled` metal (the same GGX
and Schlick Fresnel, up to separable vs height-correlated masking). Exits non-zero on failure.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from scene import Material

SAMPLES = 1 << 20
ALBEDO_TOLERANCE = 0.02  # absolute; the uniform estimate of a glossy lobe is the noisy one
# Height-correlated masking never shadows more than separable masking (Mitsuba's), so a metal's
# albedo may exceed `principled`'s by a little at grazing angles (2.5% at cos 0.1), never less.
METAL_EXCESS = (-0.002, 0.04)
MATERIALS = [
    Material([1.0, 1.0, 1.0], 1.0, 0.0),
    Material([0.8, 0.5, 0.3], 1.0, 0.0),
    Material([0.8, 0.5, 0.3], 1.0, 0.0, specular=0.0),
    Material([0.9, 0.9, 0.9], 0.5, 0.5),
    Material([1.0, 0.77, 0.34], 0.4, 1.0),
    Material([1.0, 1.0, 1.0], 0.3, 1.0),
]
COS_THETA_I = [0.95, 0.5, 0.1]


def main() -> int:
    import drjit as dr
    import mitsuba as mi

    mi.set_variant("llvm_ad_rgb")
    import contract_bsdf

    contract_bsdf.register()
    rng = np.random.default_rng(1)

    def uniforms(dims: int):
        return [mi.Float(rng.random(SAMPLES).astype(np.float32)) for _ in range(dims)]

    def mean_rgb(color) -> np.ndarray:
        return np.array([dr.mean(color.x)[0], dr.mean(color.y)[0], dr.mean(color.z)[0]])

    def albedo(bsdf, si) -> np.ndarray:
        (s1,), s2 = uniforms(1), mi.Point2f(*uniforms(2))
        return mean_rgb(bsdf.sample(mi.BSDFContext(), si, s1, s2)[1])

    failures = 0
    for material in MATERIALS:
        bsdf = mi.load_dict(contract_bsdf.scene_dict(material))
        for cos_i in COS_THETA_I:
            si = dr.zeros(mi.SurfaceInteraction3f, SAMPLES)
            si.wi = mi.Vector3f(math.sqrt(1 - cos_i * cos_i), 0.0, cos_i)
            si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
            ctx = mi.BSDFContext()

            s1, s2 = uniforms(1)[0], mi.Point2f(*uniforms(2))
            sampled, weight = bsdf.sample(ctx, si, s1, s2)
            by_sampling = mean_rgb(weight)
            wo = mi.warp.square_to_uniform_hemisphere(mi.Point2f(*uniforms(2)))
            by_uniform = mean_rgb(bsdf.eval(ctx, si, wo)) * 2 * math.pi
            pdf_error = dr.max(dr.abs(bsdf.pdf(ctx, si, sampled.wo) - sampled.pdf))[0]
            ok = np.all(np.abs(by_sampling - by_uniform) < ALBEDO_TOLERANCE) and pdf_error < 1e-3
            line = (
                f"{material} cos_i={cos_i}: albedo sampled {by_sampling.round(4)} "
                f"uniform {by_uniform.round(4)}, pdf error {pdf_error:.1e}"
            )
            if material.metallic == 0.0 and material.specular == 0.0:
                # Purely Lambertian: the albedo is the base colour at every angle.
                ok &= np.all(np.abs(by_sampling - material.base_color) < 1e-3)
            if material.metallic == 1.0:
                principled = mi.load_dict(
                    {
                        "type": "principled",
                        "base_color": {"type": "rgb", "value": material.base_color},
                        "metallic": 1.0,
                        "roughness": material.roughness,
                    }
                )
                reference = albedo(principled, si)
                excess = by_sampling / reference - 1
                ok &= np.all((METAL_EXCESS[0] < excess) & (excess < METAL_EXCESS[1]))
                line += f", principled {reference.round(4)}"
            print(("ok    " if ok else "FAIL  ") + line)
            failures += not ok
    print(f"{len(MATERIALS) * len(COS_THETA_I) - failures} passed, {failures} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
