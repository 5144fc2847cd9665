//! DOT and JSON views of a plan.

mod common;

use std::collections::HashMap;

use common::*;
use probelight_graph::*;

/// a -> b -> c -> out with an aliased c, plus a culled debug pass.
fn plan() -> Plan {
    let mut graph = RenderGraph::<()>::new();
    let a = graph.create_image("gbuffer_albedo", rgba8());
    let b = graph.create_image("hdr", full(vk::Format::R16G16B16A16_SFLOAT));
    let c = graph.create_image("glow", rgba8());
    let debug = graph.create_image("debug \"view\"", rgba8());
    let out = import_swapchain(&mut graph);
    let mut p = graph.add_pass("gbuffer", PassKind::Graphics);
    let a = p.write_color(a, clear_color());
    drop(p);
    let mut p = graph.add_pass("lighting", PassKind::Graphics);
    p.read_sampled(&a, FRAGMENT);
    let b = p.write_color(b, clear_color());
    drop(p);
    let mut p = graph.add_pass("debug_albedo", PassKind::Graphics);
    p.read_sampled(&a, FRAGMENT);
    p.write_color(debug, clear_color());
    drop(p);
    let mut p = graph.add_pass("glow", PassKind::Compute);
    p.read_sampled(&b, COMPUTE);
    let c = p.write_storage(c, COMPUTE);
    drop(p);
    let mut p = graph.add_pass("tonemap", PassKind::Graphics);
    p.read_sampled(&b, FRAGMENT);
    p.read_sampled(&c, FRAGMENT);
    let out = p.write_color(out, LoadOp::DontCare);
    drop(p);
    graph.add_pass("present", PassKind::Graphics).present(out);
    compile(graph)
}

#[test]
fn dot_shows_passes_resources_barriers_aliases_and_culling() {
    let plan = plan();
    let notes = HashMap::from([("lighting".to_owned(), "GPU 1.250 ms".to_owned())]);
    let dot = plan.to_dot(Some(&notes));
    assert!(dot.starts_with("digraph render_graph {"));
    assert!(dot.trim_end().ends_with('}'));
    for name in ["gbuffer", "lighting", "glow", "tonemap", "present"] {
        assert!(
            dot.contains(&format!(": {name}\\n")),
            "pass {name} in\n{dot}"
        );
    }
    assert!(dot.contains("GPU 1.250 ms"), "{dot}");
    // The culled pass and its edges are grey and dashed; the label says why.
    assert!(
        dot.contains("debug_albedo\\nculled: nobody reads debug \\\"view\\\""),
        "{dot}"
    );
    assert!(dot.contains("color=grey"));
    // Edges carry the derived transition.
    assert!(dot.contains("ATTACHMENT_OPTIMAL -> READ_ONLY_OPTIMAL\\nCOLOR_ATTACHMENT_OUTPUT / COLOR_ATTACHMENT_WRITE\\n-> FRAGMENT_SHADER / SHADER_SAMPLED_READ"), "{dot}");
    // hdr is read by glow and tonemap in one layout: the second edge says so.
    assert!(dot.contains("READ_ONLY_OPTIMAL (no barrier)"), "{dot}");
    // glow reuses gbuffer_albedo's bytes.
    assert_eq!(plan.images[2].previous_occupant, Some(ResourceId(0)));
    assert!(dot.contains("reuses 'gbuffer_albedo'"), "{dot}");
    assert!(dot.contains("(aliasing barrier)"), "{dot}");
    assert!(dot.contains("slot @"));
    assert!(dot.contains("aliased"));
    // Imported resources are drawn doubled.
    assert!(dot.contains("peripheries=2"));
}

#[test]
fn json_has_the_plan_in_order_with_memory_report() {
    let plan = plan();
    let json = plan.to_json();
    let passes: Vec<&str> = json["passes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        passes,
        ["gbuffer", "lighting", "glow", "tonemap", "present"]
    );
    assert_eq!(json["culled"][0]["name"], "debug_albedo");
    let memory = &json["memory"];
    assert!(
        memory["aliased_bytes"].as_u64().unwrap() < memory["unaliased_bytes"].as_u64().unwrap()
    );
    let barrier = &json["passes"][1]["image_barriers"][0];
    assert_eq!(barrier["src_stage"], "COLOR_ATTACHMENT_OUTPUT");
    assert_eq!(barrier["old_layout"], "ATTACHMENT_OPTIMAL");
    assert_eq!(barrier["new_layout"], "READ_ONLY_OPTIMAL");
    assert_eq!(json["passes"][0]["image_barriers"][0]["src_access"], "NONE");
    assert_eq!(json["images"][0]["lifetime"], serde_json::json!([0, 1]));
    assert_eq!(
        json["images"][2]["alias"]["offset"],
        json["images"][0]["alias"]["offset"]
    );
    assert_eq!(json["images"][2]["previous_occupant"], 0);
    assert_eq!(json["images"][0]["format"], "R8G8B8A8_UNORM");
    assert_eq!(json["images"][0]["usage"], "SAMPLED | COLOR_ATTACHMENT");
    assert_eq!(
        json["passes"][0]["color_attachments"][0]["load"],
        serde_json::json!({"Clear": {"Color": [0.0, 0.0, 0.0, 0.0]}})
    );
    assert_eq!(json["passes"][0]["kind"], "Graphics");
}
