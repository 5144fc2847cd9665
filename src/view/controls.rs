//! The overlay's controls applied to the window: each change invalidates only what depends on
//! it. A new light placement, shadow-map size, count, filter or bias re-uploads the lights
//! (their shadow maps are then re-rendered); the reflection and facet-shadow switches rewrite
//! the frame data alone; anything else the shaded image depends on restarts the still view's
//! mean; exposure, glow and the vignette only post-process the kept image.

use anyhow::Result;

use super::overlay::OverlayFrame;
use super::panel::{self, Controls, Readout};
use super::App;
use crate::env::LightPosition;
use crate::frame::{Output, ShadowFilter, SsaaShading};
use crate::passes::debug_view::DebugView;

impl App {
    /// Runs the overlay's user interface (when it is shown) and applies what it changed.
    pub(super) fn run_overlay(&mut self) -> Result<Option<OverlayFrame>> {
        let mut controls = self.controls();
        let before = controls.clone();
        let (Some(overlay), Some(target)) = (self.overlay.as_mut(), self.target.as_ref()) else {
            return Ok(None);
        };
        if self.lights_plot.is_none() && overlay.visible {
            let job = &self.job;
            let image = crate::env::lights_image(&job.environment, &job.lights, 512);
            self.lights_plot = Some(overlay.texture("lights over the map", &image));
        }
        let readout = Readout {
            width: self.settings.width,
            height: self.settings.height,
            lights_placed: self.job.lights.lights.len() as u32,
            shadow_maps: self.scene.as_ref().map_or(0, |s| s.shadow_map_count),
            frames: &self.stats.timings[self.stats.timings.len().saturating_sub(panel::HISTORY)..],
            memory: self.memory.as_ref(),
            shader_error: self.shader_error.as_deref(),
            load_error: self.load_error.as_deref(),
            lights_plot: self.lights_plot.as_ref(),
            shadow_map: match (self.settings.debug_view, self.scene.as_ref()) {
                (Some(DebugView::ShadowMap(map)), Some(scene)) => scene.shadow_map_summary(map),
                _ => None,
            },
            refinement: self
                .mean
                .as_ref()
                .filter(|m| m.limit > 1)
                .map(|m| (m.frames, m.limit, self.convergence.estimate.map(|e| e.1))),
        };
        let help = self.help;
        let mut open_file = false;
        let frame = overlay.run(&self.renderer.ctx, &target.window, |ui| {
            open_file = panel::show(ui, &mut controls, &readout, help);
        })?;
        if open_file {
            overlay.open_file_dialog();
            target.window.request_redraw();
        }
        if let Some(path) = overlay.take_picked_file() {
            self.open_file(&path);
        }
        if controls != before {
            self.apply(&before, &controls)?;
        }
        Ok(frame)
    }

    fn controls(&self) -> Controls {
        let s = &self.settings;
        let render = &self.job.scene.file.render;
        Controls {
            lights: render.lights,
            method: self.job.method,
            hemisphere: self.job.hemisphere,
            shadows: s.shadows,
            shadow_lod: render.shadow_lod,
            shadow_moments: s.shadow_filter == ShadowFilter::Moments,
            shadow_culling: s.shadow_culling,
            geometry_lod: s.geometry_lod,
            back_face_culling: s.back_face_culling,
            coverage: s.coverage,
            shadow_bias: render.shadow_bias,
            shadow_resolution: s.shadow_resolution,
            shadow_maps: s.shadow_maps,
            batch: s.batch,
            ssaa: s.ssaa,
            ssaa_edges_only: s.ssaa_shading == SsaaShading::Edges,
            gbuffer: s.gbuffer,
            reflection: render.reflection,
            facet_shadows: render.facet_shadows,
            exposure: s.exposure,
            auto_exposure: s.auto_exposure,
            glow: s.glow.is_some(),
            glow_strength: self.glow.strength,
            glow_levels: self.glow.levels,
            vignette: s.vignette.unwrap_or(0.0),
            accumulate: self.accumulate_limit,
            debug_view: s.debug_view,
        }
    }

    fn apply(&mut self, old: &Controls, new: &Controls) -> Result<()> {
        let placed = |app: &App| (app.job.lights.lights.len() as u32).max(1);
        let placement = |c: &Controls| (c.lights, c.method, c.hemisphere);
        if placement(new) != placement(old) {
            let job = &mut self.job;
            job.scene.file.render.lights = new.lights;
            job.method = new.method;
            job.hemisphere = new.hemisphere;
            let n = new.lights as usize;
            job.lights =
                job.extract_lights(&job.environment, n, new.method, LightPosition::Centroid);
            self.frame_lights = Default::default();
            self.lights_plot = None;
            // The shadow maps and batches follow the new count as they would at start-up.
            let fresh = self.job.settings(Output::Ldr)?;
            self.settings.shadow_maps = fresh.shadow_maps;
            self.settings.batch = fresh.batch;
        } else {
            self.settings.shadow_maps = new.shadow_maps.clamp(1, placed(self));
            self.settings.batch = new.batch.clamp(1, placed(self));
        }
        if new.hemisphere != old.hemisphere {
            // The reflected environment is cut to the lights' hemisphere at upload: the next
            // frame uploads the scene again.
            self.discard_scene()?;
        }
        let s = &mut self.settings;
        s.shadows = new.shadows;
        s.shadow_filter = if new.shadow_moments {
            ShadowFilter::Moments
        } else {
            ShadowFilter::Pcf
        };
        s.shadow_culling = new.shadow_culling;
        s.geometry_lod = new.geometry_lod;
        s.back_face_culling = new.back_face_culling;
        s.coverage = new.coverage;
        s.shadow_resolution = new.shadow_resolution;
        s.ssaa = new.ssaa;
        s.ssaa_shading = if new.ssaa_edges_only {
            SsaaShading::Edges
        } else {
            SsaaShading::EverySample
        };
        s.gbuffer = new.gbuffer;
        self.job.scene.file.render.reflection = new.reflection;
        self.job.scene.file.render.facet_shadows = new.facet_shadows;
        self.job.scene.file.render.shadow_lod = new.shadow_lod;
        self.job.scene.file.render.shadow_bias = new.shadow_bias;
        s.exposure = new.exposure;
        s.auto_exposure = new.auto_exposure;
        self.glow.strength = new.glow_strength;
        self.glow.levels = new.glow_levels;
        s.glow = new.glow.then_some(self.glow);
        s.vignette = (new.vignette > 0.0).then_some(new.vignette);
        self.accumulate_limit = new.accumulate;
        s.debug_view = new.debug_view;

        let changed = Invalidated::by(old, new);
        self.lights_stale |= changed.lights;
        self.switches_stale |= changed.switches;
        if let Some(mean) = self.mean.as_mut() {
            // Any prefix of the frames' light sets is stratified: a new limit goes on from
            // the frames there are (or ends the mean there). Otherwise a mean that stopped
            // where it converged stays stopped.
            if old.accumulate != new.accumulate || changed.shaded_image {
                mean.limit = self.accumulate_limit;
            }
            if changed.shaded_image {
                mean.restart();
            }
        }
        Ok(())
    }
}

/// What a change of the controls invalidates.
#[derive(Debug, PartialEq)]
struct Invalidated {
    /// The lights and their shadow data must be uploaded again (their maps re-rendered).
    lights: bool,
    /// The frame data's switches (`SceneGpu::set_switches`) must be rewritten.
    switches: bool,
    /// The shaded image the still view's mean is of: the mean starts over.
    shaded_image: bool,
}

impl Invalidated {
    fn by(old: &Controls, new: &Controls) -> Invalidated {
        let lights = |c: &Controls| {
            (
                c.lights,
                c.method,
                c.hemisphere,
                c.shadow_resolution,
                c.shadow_maps,
                c.shadow_lod,
                // The frame data says which filter the light batch uses.
                c.shadow_moments,
                // The depth bias and the normal offset are part of the maps.
                c.shadow_bias,
                // So is which faces they draw (the bias at a caster's outline).
                c.back_face_culling,
            )
        };
        // Everything but exposure, glow, the vignette, the debug view (which leaves the mean
        // alone), the shadow culling (the same image) and the frames the mean may take
        // changes the shaded image.
        let with_old_post = Controls {
            accumulate: old.accumulate,
            debug_view: old.debug_view,
            shadow_culling: old.shadow_culling,
            exposure: old.exposure,
            auto_exposure: old.auto_exposure,
            glow: old.glow,
            glow_strength: old.glow_strength,
            glow_levels: old.glow_levels,
            vignette: old.vignette,
            ..new.clone()
        };
        Invalidated {
            lights: lights(old) != lights(new),
            switches: (old.reflection, old.facet_shadows) != (new.reflection, new.facet_shadows),
            shaded_image: with_old_post != *old,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{Controls, Invalidated};
    use crate::env::{Hemisphere, Method};
    use crate::passes::debug_view::DebugView;
    use crate::passes::gbuffer::GBufferLayout;

    fn controls() -> Controls {
        Controls {
            lights: 64,
            method: Method::MedianCut,
            hemisphere: Hemisphere::Upper,
            shadows: true,
            shadow_lod: true,
            shadow_moments: false,
            shadow_culling: true,
            geometry_lod: true,
            back_face_culling: true,
            coverage: true,
            shadow_bias: 1.0,
            shadow_resolution: 1024,
            shadow_maps: 32,
            batch: 64,
            ssaa: 1,
            ssaa_edges_only: true,
            gbuffer: GBufferLayout::Lean,
            reflection: true,
            facet_shadows: true,
            exposure: 1.0,
            auto_exposure: false,
            glow: true,
            glow_strength: 0.1,
            glow_levels: 5,
            vignette: 0.0,
            accumulate: 64,
            debug_view: None,
        }
    }

    #[test]
    fn each_control_invalidates_what_depends_on_it() {
        let old = controls();
        let check = |change: fn(&mut Controls), lights: bool, shaded_image: bool| {
            let mut new = controls();
            change(&mut new);
            let switches =
                (new.reflection, new.facet_shadows) != (old.reflection, old.facet_shadows);
            assert_eq!(
                Invalidated::by(&old, &new),
                Invalidated {
                    lights,
                    switches,
                    shaded_image
                },
                "{new:?}"
            );
        };
        check(|c| c.exposure = 2.0, false, false);
        check(|c| c.glow = false, false, false);
        check(|c| c.glow_levels = 3, false, false);
        check(|c| c.vignette = 0.5, false, false);
        check(|c| c.shadow_bias = 0.0, true, true);
        check(|c| c.auto_exposure = true, false, false);
        check(|c| c.debug_view = Some(DebugView::Normal), false, false);
        check(|c| c.lights = 128, true, true);
        check(|c| c.method = Method::Uniform, true, true);
        check(|c| c.hemisphere = Hemisphere::Full, true, true);
        check(|c| c.shadow_lod = false, true, true);
        check(|c| c.shadow_moments = true, true, true);
        check(|c| c.shadow_culling = false, false, false);
        check(|c| c.geometry_lod = false, false, true);
        check(|c| c.back_face_culling = false, true, true);
        check(|c| c.coverage = false, false, true);
        check(|c| c.shadow_resolution = 512, true, true);
        check(|c| c.shadow_maps = 8, true, true);
        // The two switches rewrite the frame data and leave the shadow maps alone.
        check(|c| c.reflection = false, false, true);
        check(|c| c.facet_shadows = false, false, true);
        check(|c| c.shadows = false, false, true);
        check(|c| c.ssaa = 2, false, true);
        check(|c| c.gbuffer = GBufferLayout::Paper, false, true);
        check(|c| c.batch = 4, false, true);
        check(|c| c.accumulate = 16, false, false);
        check(|_| {}, false, false);
    }
}
