//! The plan as Graphviz DOT (for people) and JSON (for scripts).
//!
//! DOT: passes are boxes in execution order, resources ellipses (imported ones doubled,
//! buffers cylinders); an edge into a pass carries the barrier recorded before it for that
//! resource, or just its layout when none is needed. Culled passes and their edges are grey
//! and dashed.

use std::collections::HashMap;
use std::fmt::Write;

use crate::plan::{vk_text, ImageBarrier, Plan, PlannedImage, PlannedPass};
use crate::resource::ResourceId;

impl Plan {
    /// Graphviz DOT of the plan; `notes` (pass name -> text, e.g. its GPU time and pipeline
    /// statistics from a run) adds lines to each pass's box.
    pub fn to_dot(&self, notes: Option<&HashMap<String, String>>) -> String {
        let mut dot = String::new();
        // Writing into a String cannot fail; the results are ignored below for that reason.
        let _ = writeln!(dot, "digraph render_graph {{");
        let _ = writeln!(dot, "  rankdir=LR;");
        let _ = writeln!(dot, "  node [fontname=\"Helvetica\", fontsize=10];");
        let _ = writeln!(dot, "  edge [fontname=\"Helvetica\", fontsize=8];");
        let _ = writeln!(dot, "  label={};", quote(&self.memory_caption()));
        for (position, pass) in self.passes.iter().enumerate() {
            let mut label = format!("{position}: {}\n{:?}", pass.name, pass.kind);
            if let Some((width, height)) = pass.render_extent {
                let _ = write!(label, " {width}x{height}");
            }
            if let Some(note) = notes.and_then(|notes| notes.get(&pass.name)) {
                let _ = write!(label, "\n{note}");
            }
            let _ = writeln!(
                dot,
                "  p{} [shape=box, style=\"rounded,filled\", fillcolor=\"#dbe8fb\", label={}];",
                pass.id.0,
                quote(&label)
            );
        }
        for pass in &self.culled {
            let label = format!(
                "{}\nculled: nobody reads {}",
                pass.name,
                pass.unread_outputs.join(", ")
            );
            let _ = writeln!(
                dot,
                "  p{} [shape=box, style=\"rounded,dashed\", color=grey, fontcolor=grey, label={}];",
                pass.id.0,
                quote(&label)
            );
        }
        for image in &self.images {
            let _ = writeln!(dot, "  i{} [{}];", image.id.0, self.image_node(image));
        }
        for buffer in &self.buffers {
            let peripheries = if buffer.imported { 2 } else { 1 };
            let label = format!("{}\n{} bytes", buffer.name, buffer.size);
            let _ = writeln!(
                dot,
                "  b{} [shape=cylinder, peripheries={peripheries}, label={}];",
                buffer.id.0,
                quote(&label)
            );
        }
        for pass in &self.passes {
            self.write_pass_edges(&mut dot, pass);
        }
        let grey = "color=grey, fontcolor=grey, style=dashed";
        for pass in &self.culled {
            let p = pass.id.0;
            for id in &pass.reads {
                let _ = writeln!(dot, "  i{} -> p{p} [{grey}];", id.0);
            }
            for id in &pass.writes {
                let _ = writeln!(dot, "  p{p} -> i{} [{grey}];", id.0);
            }
            for id in &pass.buffer_reads {
                let _ = writeln!(dot, "  b{} -> p{p} [{grey}];", id.0);
            }
            for id in &pass.buffer_writes {
                let _ = writeln!(dot, "  p{p} -> b{} [{grey}];", id.0);
            }
        }
        dot.push_str("}\n");
        dot
    }

    /// The plan as JSON: passes in order, barriers, lifetimes, alias offsets and the memory
    /// report (`aliased_bytes`, `unaliased_bytes`).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("a plan has only string map keys, so it serialises")
    }

    fn memory_caption(&self) -> String {
        let m = &self.memory;
        format!(
            "transient images: {} aliased, {} unaliased ({} in use)",
            mib(m.aliased_bytes),
            mib(m.unaliased_bytes),
            if m.aliasing { "aliased" } else { "unaliased" }
        )
    }

    fn image_node(&self, image: &PlannedImage) -> String {
        let mut label = format!(
            "{}\n{}x{} {}",
            image.name,
            image.width,
            image.height,
            vk_text(&image.format)
        );
        if let Some(slot) = image.alias {
            let _ = write!(label, "\nslot @{} +{}", mib(slot.offset), mib(slot.size));
        }
        if let Some(previous) = image.previous_occupant {
            let _ = write!(label, "\nreuses '{}'", self.image_name(previous));
        }
        if image.lifetime.is_none() {
            label.push_str("\nunused");
        }
        let peripheries = if image.imported { 2 } else { 1 };
        format!(
            "shape=ellipse, peripheries={peripheries}, label={}",
            quote(&label)
        )
    }

    fn image_name(&self, id: ResourceId) -> &str {
        self.images
            .get(id.0 as usize)
            .map_or("?", |i| i.name.as_str())
    }

    /// The barrier (or layout) goes on the edge into the pass when the pass reads the
    /// resource, else on its write edge.
    fn write_pass_edges(&self, dot: &mut String, pass: &PlannedPass) {
        let p = pass.id.0;
        for image_use in &pass.image_uses {
            let id = image_use.image;
            let barrier = pass.image_barriers.iter().find(|b| b.image == id);
            let label = match barrier {
                Some(barrier) => barrier_label(barrier),
                None => format!("{} (no barrier)", vk_text(&image_use.layout)),
            };
            let reads = pass.reads.contains(&id);
            let writes = pass.writes.contains(&id);
            if reads || !writes {
                let _ = writeln!(dot, "  i{} -> p{p} [label={}];", id.0, quote(&label));
            }
            if writes {
                let write_label = if reads { String::new() } else { label };
                let _ = writeln!(dot, "  p{p} -> i{} [label={}];", id.0, quote(&write_label));
            }
        }
        for id in &pass.buffer_reads {
            let _ = writeln!(dot, "  b{} -> p{p};", id.0);
        }
        for id in &pass.buffer_writes {
            let _ = writeln!(dot, "  p{p} -> b{};", id.0);
        }
    }
}

fn barrier_label(barrier: &ImageBarrier) -> String {
    let mut label = format!(
        "{} -> {}\n{} / {}\n-> {} / {}",
        vk_text(&barrier.old_layout),
        vk_text(&barrier.new_layout),
        vk_text(&barrier.src_stage),
        vk_text(&barrier.src_access),
        vk_text(&barrier.dst_stage),
        vk_text(&barrier.dst_access)
    );
    if barrier.aliased_from.is_some() {
        label.push_str("\n(aliasing barrier)");
    }
    label
}

fn mib(bytes: u64) -> String {
    format!("{:.2} MiB", bytes as f64 / (1024.0 * 1024.0))
}

/// A DOT string literal.
fn quote(text: &str) -> String {
    let escaped = text
        .replace('\\', "\\\\")
        .replace('"', "\\\"")
        .replace('\n', "\\n");
    format!("\"{escaped}\"")
}
