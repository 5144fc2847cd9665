"""The contract's material as a Mitsuba 3 BSDF plugin, `probelight_contract`.

CONTRACT.md "Materials": f_r = base_color * (1 - metallic) / pi + D * V * F, with D the GGX
(Trowbridge-Reitz) distribution of alpha = roughness^2, V the height-correlated Smith
visibility term and F Schlick's Fresnel with F0 = mix(0.04, base_color, metallic), the
dielectric part weighted by the material's `specular` (as the renderer's shaders/include/
brdf.glsl: F = mix(specular * Schlick(0.04), Schlick(base_color), metallic)). Mitsuba has no
built-in BSDF that adds a 4% GGX lobe to a Lambertian one, so the reference implements the
formula itself rather than approximating it with `diffuse` / `principled` / `blendbsdf`.

Import this module after `mitsuba.set_variant(...)` (the plugin derives from that variant's
`mi.BSDF`) and call `register()`; `scene_dict(material)` is then a BSDF for a scene dictionary.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

PLUGIN = "probelight_contract"
DIELECTRIC_F0 = 0.04
# alpha below this makes D a near-delta that neither the renderer nor Monte Carlo resolve.
MIN_ALPHA = 1e-3
# The specular lobe is sampled at least this often, so Fresnel's rise at grazing angles (which
# the lobe weights below do not see) is never starved of samples.
MIN_SPECULAR_PROBABILITY = 0.1


class ContractBSDF(mi.BSDF):
    def __init__(self, props: mi.Properties):
        mi.BSDF.__init__(self, props)
        base = [float(c) for c in props["base_color"]]
        roughness = float(props["roughness"])
        self.metallic = float(props["metallic"])
        self.dielectric_weight = (1.0 - self.metallic) * float(props["specular"])
        self.base_color = mi.Color3f(base)
        self.diffuse = self.base_color * (1.0 - self.metallic)
        self.alpha = max(roughness * roughness, MIN_ALPHA)
        self.distribution = mi.MicrofacetDistribution(mi.MicrofacetType.GGX, self.alpha, True)
        diffuse_weight = sum(base) / 3 * (1.0 - self.metallic)
        specular_weight = self.dielectric_weight * DIELECTRIC_F0 + self.metallic * sum(base) / 3
        if specular_weight > 0:
            self.specular_probability = max(
                specular_weight / (diffuse_weight + specular_weight), MIN_SPECULAR_PROBABILITY
            )
        else:
            self.specular_probability = 0.0  # no specular lobe at all
        flags = (
            mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.FrontSide
        )
        self.m_components = [flags]
        self.m_flags = flags

    def _eval_pdf(self, si: mi.SurfaceInteraction3f, wo: mi.Vector3f):
        """(f_r * cos(theta_o), pdf of `sample` choosing wo), both in the local shading frame."""
        cos_i = mi.Frame3f.cos_theta(si.wi)
        cos_o = mi.Frame3f.cos_theta(wo)
        valid = (cos_i > 0) & (cos_o > 0)
        half = dr.normalize(si.wi + wo)
        cos_h = mi.Frame3f.cos_theta(half)
        alpha2 = self.alpha * self.alpha
        d = alpha2 / (dr.pi * dr.square(cos_h * cos_h * (alpha2 - 1) + 1))
        visibility = 0.5 / (
            cos_o * dr.sqrt(cos_i * cos_i * (1 - alpha2) + alpha2)
            + cos_i * dr.sqrt(cos_o * cos_o * (1 - alpha2) + alpha2)
        )
        grazing = dr.power(1 - dr.clip(dr.dot(si.wi, half), 0, 1), 5)
        fresnel = self.dielectric_weight * (
            DIELECTRIC_F0 + (1 - DIELECTRIC_F0) * grazing
        ) + self.metallic * (self.base_color + (1 - self.base_color) * grazing)
        value = (self.diffuse * dr.inv_pi + d * visibility * fresnel) * cos_o

        specular_pdf = self.distribution.pdf(si.wi, half) / (4 * dr.abs_dot(wo, half))
        diffuse_pdf = cos_o * dr.inv_pi
        p = self.specular_probability
        pdf = p * specular_pdf + (1 - p) * diffuse_pdf
        return dr.select(valid, value, 0), dr.select(valid, pdf, 0)

    def eval(self, ctx, si, wo, active=True):
        return self._eval_pdf(si, wo)[0]

    def pdf(self, ctx, si, wo, active=True):
        return self._eval_pdf(si, wo)[1]

    def eval_pdf(self, ctx, si, wo, active=True):
        return self._eval_pdf(si, wo)

    def sample(self, ctx, si, sample1, sample2, active=True):
        choose_specular = sample1 < self.specular_probability
        normal, _ = self.distribution.sample(si.wi, sample2)
        specular_wo = mi.reflect(si.wi, normal)
        diffuse_wo = mi.warp.square_to_cosine_hemisphere(sample2)
        wo = dr.select(choose_specular, specular_wo, diffuse_wo)

        value, pdf = self._eval_pdf(si, wo)
        bs = mi.BSDFSample3f()
        bs.wo = wo
        bs.pdf = pdf
        bs.eta = 1.0
        bs.sampled_type = mi.UInt32(
            dr.select(
                choose_specular,
                mi.UInt32(+mi.BSDFFlags.GlossyReflection),
                mi.UInt32(+mi.BSDFFlags.DiffuseReflection),
            )
        )
        bs.sampled_component = mi.UInt32(0)
        ok = active & (pdf > 0) & (mi.Frame3f.cos_theta(si.wi) > 0)
        return bs, dr.select(ok, value / dr.select(pdf > 0, pdf, 1), 0)

    def traverse(self, callback):
        pass

    def to_string(self):
        return (
            f"ContractBSDF[base_color={self.base_color}, metallic={self.metallic}, "
            f"dielectric_weight={self.dielectric_weight}, alpha={self.alpha}, "
            f"specular_probability={self.specular_probability}]"
        )


def register():
    mi.register_bsdf(PLUGIN, lambda props: ContractBSDF(props))


def scene_dict(material) -> dict:
    """The BSDF of a scene.Material, for `mi.load_dict`."""
    return {
        "type": PLUGIN,
        "base_color": mi.ScalarColor3f(material.base_color),
        "roughness": material.roughness,
        "metallic": material.metallic,
        "specular": material.specular,
    }
