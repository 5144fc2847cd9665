//! What the overlay shows: the frame rate, each pass's GPU time over the last frames as
//! stacked bars (the profiler's view), the transient memory, and the controls ([`Controls`]),
//! plus the key help (H).

use egui::{Color32, RichText, Ui};
use probelight_graph::MemoryReport;

use crate::env::{Hemisphere, Method};
use crate::passes::debug_view::DebugView;
use crate::passes::gbuffer::GBufferLayout;
use crate::passes::glow::MAX_GLOW_LEVELS;
use crate::renderer::ShadowMapSummary;
use crate::scene::MAX_SHADOW_BIAS;
use crate::vk::FrameTimings;

/// Frames the pass-time chart spans.
pub const HISTORY: usize = 90;

/// The settings the panel edits. The window compares them before and after the panel ran and
/// invalidates what a change needs: a new light set, a restarted mean, or nothing (exposure
/// and glow only post-process the kept image).
#[derive(Clone, Debug, PartialEq)]
pub struct Controls {
    pub lights: u32,
    pub method: Method,
    pub hemisphere: Hemisphere,
    pub shadows: bool,
    pub shadow_resolution: u32,
    pub shadow_maps: u32,
    /// Shadow level of detail (map size by energy, simplified casters).
    pub shadow_lod: bool,
    /// Pre-filtered shadow maps (`--shadow-filter moments`) instead of PCF.
    pub shadow_moments: bool,
    /// Per-tile culling of the shadow lookups (`--no-shadow-culling` switches it off).
    pub shadow_culling: bool,
    /// Simplified copies of meshes finer than their pixels (`--no-geometry-lod` switches it off).
    pub geometry_lod: bool,
    /// Back faces of solids seen from outside culled (`--no-back-face-culling` switches it
    /// off).
    pub back_face_culling: bool,
    /// Outline pixels weighed by their coverage (`--no-coverage` switches it off).
    pub coverage: bool,
    /// Lights behind the facet under a sample hidden from it (`--no-facet-shadows` switches
    /// it off).
    pub facet_shadows: bool,
    /// Scale of the shadow bias (`--shadow-bias`; 0 shows acne).
    pub shadow_bias: f32,
    pub batch: u32,
    pub ssaa: u32,
    pub ssaa_edges_only: bool,
    pub gbuffer: GBufferLayout,
    pub reflection: bool,
    pub exposure: f32,
    pub auto_exposure: bool,
    pub glow: bool,
    pub glow_strength: f32,
    pub glow_levels: u32,
    /// Vignette strength (`--vignette`; 0: no pass).
    pub vignette: f32,
    pub accumulate: u32,
    /// A G-buffer target or a shadow map in place of the shaded image.
    pub debug_view: Option<DebugView>,
}

/// What the panel reports.
pub struct Readout<'a> {
    pub width: u32,
    pub height: u32,
    /// The lights the placement kept (merging can leave fewer than asked for).
    pub lights_placed: u32,
    /// The shadow maps the lights share (for the shadow-map view).
    pub shadow_maps: u32,
    /// The last frames' timings, oldest first.
    pub frames: &'a [(f64, FrameTimings)],
    pub memory: Option<&'a MemoryReport>,
    /// Frames refined so far, the limit and the last convergence estimate (the relMSE of the
    /// mean against its first half, `accumulate::Convergence`), for a still view that
    /// accumulates.
    pub refinement: Option<(u32, u32, Option<f64>)>,
    /// The last shader reload's error (the last good pipelines keep running).
    pub shader_error: Option<&'a str>,
    /// The last scene reload's error (the view keeps its scene).
    pub load_error: Option<&'a str>,
    /// The lights drawn over the environment map (as `lights --plot`).
    pub lights_plot: Option<&'a egui::TextureHandle>,
    /// With the shadow-map view: what the shown map serves.
    pub shadow_map: Option<ShadowMapSummary>,
}

/// Draws the panel (and the key help when `help`), editing `controls`. Returns whether its
/// "open a file" button was clicked.
pub fn show(ui: &mut Ui, controls: &mut Controls, readout: &Readout, help: bool) -> bool {
    let ctx = ui.ctx().clone();
    let mut open_file = false;
    egui::Window::new("probelight")
        .default_pos([8.0, 8.0])
        .default_width(420.0)
        .show(&ctx, |ui| {
            egui::ScrollArea::vertical()
                .auto_shrink([false, true])
                .show(ui, |ui| open_file = sections(ui, controls, readout));
        });
    if help {
        egui::Window::new("Keys")
            .default_pos([440.0, 8.0])
            .show(&ctx, |ui| {
                for (key, what) in KEYS {
                    ui.horizontal(|ui| {
                        ui.monospace(*key);
                        ui.label(*what);
                    });
                }
            });
    }
    open_file
}

/// The panel's sections; returns whether "open a file" was clicked.
fn sections(ui: &mut Ui, controls: &mut Controls, readout: &Readout) -> bool {
    status(ui, readout);
    let open_file = ui
        .button("Open an environment map or a model... (O)")
        .clicked();
    debug_view_control(ui, &mut controls.debug_view, readout);
    egui::CollapsingHeader::new("GPU passes")
        .default_open(true)
        .show(ui, |ui| pass_chart(ui, readout.frames));
    egui::CollapsingHeader::new("Lights and shadows").show(ui, |ui| light_controls(ui, controls));
    if let Some(plot) = readout.lights_plot {
        egui::CollapsingHeader::new("Lights over the map").show(ui, |ui| {
            let width = ui.available_width();
            ui.add(egui::Image::new(plot).fit_to_exact_size(egui::vec2(width, width / 2.0)));
        });
    }
    egui::CollapsingHeader::new("Shading").show(ui, |ui| shading_controls(ui, controls));
    egui::CollapsingHeader::new("Exposure and glow")
        .default_open(true)
        .show(ui, |ui| post_controls(ui, controls));
    ui.label(RichText::new("F1 hides this panel, H lists the keys").weak());
    open_file
}

/// The window's keys and mouse, as the help lists them.
pub const KEYS: &[(&str, &str)] = &[
    ("drag  ", "orbit the camera around its target"),
    ("wheel ", "zoom"),
    ("S     ", "shadows on / off"),
    ("G     ", "glow on / off"),
    ("+ / - ", "exposure up / down half a stop"),
    (
        "P     ",
        "screenshot: probelight-N.png and probelight-N.exr",
    ),
    (
        "V     ",
        "next view: shaded, G-buffer targets, shadow map, glow level",
    ),
    (
        "R     ",
        "reload the scene (or drop a .hdr, .exr, .glb, .gltf)",
    ),
    (
        "O     ",
        "open an environment map or a model (a file dialog)",
    ),
    ("F1    ", "overlay on / off"),
    ("H     ", "this help"),
    ("      ", "saving a file in shaders/ rebuilds its pipelines"),
    ("Esc, Q", "quit"),
];

fn status(ui: &mut Ui, readout: &Readout) {
    if let Some(error) = readout.load_error {
        ui.label(RichText::new(format!("loading failed: {error}")).color(Color32::LIGHT_RED));
    }
    if let Some(error) = readout.shader_error {
        ui.label(RichText::new(format!("shader reload failed: {error}")).color(Color32::LIGHT_RED));
    }
    let recent = &readout.frames[readout.frames.len().saturating_sub(30)..];
    let mean = |f: fn(&(f64, FrameTimings)) -> f64| {
        (!recent.is_empty()).then(|| recent.iter().map(f).sum::<f64>() / recent.len() as f64)
    };
    if let (Some(wall), Some(gpu)) = (mean(|f| f.0), mean(|f| f.1.gpu_total_ms)) {
        ui.label(
            RichText::new(format!(
                "{:.1} frames/s   frame {wall:.1} ms   GPU {gpu:.1} ms",
                1e3 / wall.max(1e-3)
            ))
            .strong(),
        );
    }
    ui.label(format!(
        "{} x {}, {} lights",
        readout.width, readout.height, readout.lights_placed
    ));
    if let Some((frames, limit, change)) = readout.refinement {
        let done = frames as f32 / limit.max(1) as f32;
        ui.add(egui::ProgressBar::new(done).text(refinement_text(frames, limit, change)));
    }
    if let Some(m) = readout.memory {
        let mib = |b: u64| b as f64 / (1024.0 * 1024.0);
        ui.label(format!(
            "transient images: {:.1} MiB aliased, {:.1} MiB unaliased",
            mib(m.aliased_bytes),
            mib(m.unaliased_bytes)
        ));
    }
}

/// A pass's family: its name without a trailing batch or level number (`light_batch_3` ->
/// `light_batch`), so that a family keeps one colour.
fn family(name: &str) -> &str {
    name.trim_end_matches(|c: char| c.is_ascii_digit())
        .trim_end_matches('_')
}

fn family_colour(family: &str) -> Color32 {
    let hash = family.bytes().fold(2166136261u32, |h, b| {
        (h ^ u32::from(b)).wrapping_mul(16777619)
    });
    let hue = (hash % 360) as f32 / 360.0;
    egui::ecolor::Hsva::new(hue, 0.65, 0.9, 1.0).into()
}

/// Each frame a bar, stacked by pass family; then the last frame's families with their times.
fn pass_chart(ui: &mut Ui, frames: &[(f64, FrameTimings)]) {
    let frames = &frames[frames.len().saturating_sub(HISTORY)..];
    let Some((_, last)) = frames.last() else {
        ui.label("no frame measured yet");
        return;
    };
    let tallest = frames
        .iter()
        .map(|(_, t)| t.passes.iter().map(|(_, ms)| ms).sum::<f64>())
        .fold(1e-3, f64::max);
    let (response, painter) =
        ui.allocate_painter(egui::vec2(ui.available_width(), 80.0), egui::Sense::hover());
    let rect = response.rect;
    painter.rect_filled(rect, 2.0, Color32::from_black_alpha(96));
    let bar_width = rect.width() / HISTORY as f32;
    for (i, (_, timings)) in frames.iter().enumerate() {
        let x = rect.left() + (HISTORY - frames.len() + i) as f32 * bar_width;
        let mut y = rect.bottom();
        for (name, ms) in &timings.passes {
            let height = (*ms / tallest) as f32 * rect.height();
            let bar = egui::Rect::from_min_max(
                egui::pos2(x, y - height),
                egui::pos2(x + bar_width.max(1.0), y),
            );
            painter.rect_filled(bar, 0.0, family_colour(family(name)));
            y -= height;
        }
    }
    painter.text(
        rect.left_top() + egui::vec2(4.0, 2.0),
        egui::Align2::LEFT_TOP,
        format!("{tallest:.1} ms"),
        egui::FontId::monospace(10.0),
        Color32::WHITE,
    );
    let mut families: Vec<(&str, f64)> = Vec::new();
    for (name, ms) in &last.passes {
        match families.iter_mut().find(|(f, _)| *f == family(name)) {
            Some((_, sum)) => *sum += ms,
            None => families.push((family(name), *ms)),
        }
    }
    egui::Grid::new("passes").num_columns(4).show(ui, |ui| {
        for (i, (name, ms)) in families.into_iter().enumerate() {
            ui.label(RichText::new(format!("■ {name}")).color(family_colour(name)));
            ui.monospace(format!("{ms:6.1} ms"));
            if i % 2 == 1 {
                ui.end_row();
            }
        }
    });
}

/// Which image the window shows: the shaded one, a G-buffer target or a shadow map.
fn debug_view_control(ui: &mut Ui, view: &mut Option<DebugView>, readout: &Readout) {
    let name = |v: &Option<DebugView>| match v {
        None => "shaded image".to_owned(),
        Some(DebugView::ShadowMap(_)) => "shadow map".to_owned(),
        Some(DebugView::GlowLevel(_)) => "glow level".to_owned(),
        Some(v) => v.to_string(),
    };
    egui::ComboBox::from_label("view")
        .selected_text(name(view))
        .show_ui(ui, |ui| {
            for choice in VIEWS {
                let selected = name(view) == name(&choice);
                if ui.selectable_label(selected, name(&choice)).clicked() && !selected {
                    *view = choice;
                }
            }
        });
    match view {
        Some(DebugView::ShadowMap(map)) => {
            let last = readout.shadow_maps.max(1) - 1;
            ui.add(egui::Slider::new(map, 0..=last).text("shadow map"));
            if let Some(summary) = &readout.shadow_map {
                ui.label(summary.to_string());
            }
        }
        Some(DebugView::GlowLevel(level)) => {
            ui.add(egui::Slider::new(level, 1..=MAX_GLOW_LEVELS).text("glow level"));
        }
        _ => {}
    }
}

/// The views the window offers, in the order V steps through them.
pub const VIEWS: [Option<DebugView>; 10] = [
    None,
    Some(DebugView::Depth),
    Some(DebugView::Normal),
    Some(DebugView::FacetNormal),
    Some(DebugView::BaseColour),
    Some(DebugView::RoughnessMetallic),
    Some(DebugView::Reflection),
    Some(DebugView::ShadowMap(0)),
    Some(DebugView::ShadowLookups),
    Some(DebugView::GlowLevel(1)),
];

/// The view after `view` in [`VIEWS`] (any shadow map counts as the shadow-map view).
pub fn next_view(view: Option<DebugView>) -> Option<DebugView> {
    let kind = |v: &Option<DebugView>| v.map(|d| std::mem::discriminant(&d));
    let now = VIEWS
        .iter()
        .position(|v| kind(v) == kind(&view))
        .unwrap_or(0);
    VIEWS[(now + 1) % VIEWS.len()]
}

fn light_controls(ui: &mut Ui, c: &mut Controls) {
    ui.add(
        egui::Slider::new(&mut c.lights, 1..=1024)
            .logarithmic(true)
            .text("lights"),
    );
    egui::ComboBox::from_label("method")
        .selected_text(c.method.name())
        .show_ui(ui, |ui| {
            for method in Method::ALL {
                ui.selectable_value(&mut c.method, method, method.name());
            }
        });
    egui::ComboBox::from_label("hemisphere")
        .selected_text(c.hemisphere.to_string())
        .show_ui(ui, |ui| {
            for hemisphere in [Hemisphere::Upper, Hemisphere::Full] {
                ui.selectable_value(&mut c.hemisphere, hemisphere, hemisphere.to_string());
            }
        });
    ui.checkbox(&mut c.shadows, "shadows");
    ui.checkbox(&mut c.shadow_lod, "shadow level of detail");
    ui.checkbox(&mut c.shadow_moments, "pre-filtered shadow maps (moments)");
    ui.checkbox(&mut c.shadow_culling, "shadow lookups culled per tile");
    // The whole range the scene file accepts: a slider clamps the value it shows.
    ui.add(
        egui::Slider::new(&mut c.shadow_bias, 0.0..=MAX_SHADOW_BIAS).text("shadow bias (0: acne)"),
    );
    egui::ComboBox::from_label("shadow map size")
        .selected_text(c.shadow_resolution.to_string())
        .show_ui(ui, |ui| {
            for size in [256, 512, 1024, 2048, 4096] {
                ui.selectable_value(&mut c.shadow_resolution, size, size.to_string());
            }
        });
    let lights = c.lights.max(1);
    ui.add(
        egui::Slider::new(&mut c.shadow_maps, 1..=lights)
            .logarithmic(true)
            .text("shadow maps"),
    );
    ui.add(
        egui::Slider::new(&mut c.batch, 1..=lights)
            .logarithmic(true)
            .text("lights per batch"),
    );
}

fn shading_controls(ui: &mut Ui, c: &mut Controls) {
    ui.add(egui::Slider::new(&mut c.ssaa, 1..=4).text("SSAA"));
    ui.checkbox(&mut c.ssaa_edges_only, "supersample edges only");
    ui.checkbox(&mut c.geometry_lod, "geometry level of detail");
    ui.checkbox(&mut c.back_face_culling, "back faces of solids culled");
    ui.checkbox(&mut c.coverage, "outline coverage");
    egui::ComboBox::from_label("G-buffer")
        .selected_text(c.gbuffer.name())
        .show_ui(ui, |ui| {
            for layout in [GBufferLayout::Lean, GBufferLayout::Paper] {
                ui.selectable_value(&mut c.gbuffer, layout, layout.name());
            }
        });
    ui.checkbox(&mut c.reflection, "environment reflection");
    ui.checkbox(&mut c.facet_shadows, "facets hide the lights behind them");
    ui.add(
        egui::Slider::new(&mut c.accumulate, 1..=1024)
            .logarithmic(true)
            .text("refine frames"),
    );
}

fn post_controls(ui: &mut Ui, c: &mut Controls) {
    ui.add(
        egui::Slider::new(&mut c.exposure, 0.01..=100.0)
            .logarithmic(true)
            .text("exposure"),
    );
    ui.checkbox(&mut c.auto_exposure, "auto exposure");
    ui.checkbox(&mut c.glow, "glow");
    ui.add_enabled(
        c.glow,
        egui::Slider::new(&mut c.glow_strength, 0.0..=1.0).text("glow strength"),
    );
    ui.add_enabled(
        c.glow,
        egui::Slider::new(&mut c.glow_levels, 1..=MAX_GLOW_LEVELS).text("glow levels"),
    );
    ui.add(egui::Slider::new(&mut c.vignette, 0.0..=1.0).text("vignette"));
}

/// How far a still view has refined: its frames, the limit and the last convergence estimate
/// (the window's title says the same).
pub fn refinement_text(frames: u32, limit: u32, change: Option<f64>) -> String {
    let converged = change.is_some_and(|c| c < crate::accumulate::CONVERGED_RELMSE);
    match (frames < limit, change) {
        (true, Some(c)) => format!("refining {frames} / {limit}, change {c:.4}"),
        (true, None) => format!("refining {frames} / {limit}"),
        (false, Some(c)) if converged => {
            format!("refined: {frames} frames, converged (change {c:.4})")
        }
        (false, _) => format!("refined: {frames} frames"),
    }
}

#[cfg(test)]
mod tests {
    use super::{family, next_view, refinement_text, VIEWS};
    use crate::passes::debug_view::DebugView;

    #[test]
    fn v_steps_through_every_view_and_back() {
        let mut view = None;
        for expected in VIEWS.iter().skip(1).chain([&None]) {
            view = next_view(view);
            assert_eq!(view, *expected);
        }
        // Any map or level counts as its view.
        let lookups = Some(DebugView::ShadowLookups);
        assert_eq!(next_view(Some(DebugView::ShadowMap(5))), lookups);
        assert_eq!(next_view(Some(DebugView::GlowLevel(4))), None);
    }

    #[test]
    fn numbered_passes_share_a_family() {
        assert_eq!(family("light_batch_12"), "light_batch");
        assert_eq!(family("glow_blur_v_3"), "glow_blur_v");
        assert_eq!(family("gbuffer"), "gbuffer");
        assert_eq!(family("shadow_maps_0"), "shadow_maps");
    }

    #[test]
    fn refinement_says_how_far_and_whether_converged() {
        assert_eq!(refinement_text(3, 64, None), "refining 3 / 64");
        assert_eq!(
            refinement_text(8, 64, Some(0.0123)),
            "refining 8 / 64, change 0.0123"
        );
        assert_eq!(
            refinement_text(32, 32, Some(0.0004)),
            "refined: 32 frames, converged (change 0.0004)"
        );
        assert_eq!(refinement_text(64, 64, Some(0.002)), "refined: 64 frames");
    }
}
