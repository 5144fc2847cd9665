//! The frame of Horsch 2008 as a render graph, with no device: per light batch, the shadow
//! maps of its lights and then the batch's lighting pass; background; a glow chain; SSAA
//! resolve; tone mapping; present. Prints what compile() derived and how long it took.
//!
//! cargo run --release --example horsch_frame -- [--lights 64] [--batch 4] [--ssaa 2]
//!     [--shadow-res 1024] [--width 1280] [--height 720] [--dot FILE] [--json]

use std::time::Instant;

use probelight_graph::*;

use vk::PipelineStageFlags2 as S;

struct Options {
    lights: u32,
    batch: u32,
    ssaa: u32,
    shadow_res: u32,
    width: u32,
    height: u32,
    dot: Option<String>,
    json: bool,
}

fn parse_options() -> Result<Options, String> {
    let mut options = Options {
        lights: 64,
        batch: 4,
        ssaa: 2,
        shadow_res: 1024,
        width: 1280,
        height: 720,
        dot: None,
        json: false,
    };
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        let mut number = || -> Result<u32, String> {
            let value = args.next().ok_or(format!("{arg} needs a value"))?;
            match value.parse() {
                Ok(n) if n > 0 => Ok(n),
                _ => Err(format!("{arg}: '{value}' is not a positive number")),
            }
        };
        match arg.as_str() {
            "--lights" => options.lights = number()?,
            "--batch" => options.batch = number()?,
            "--ssaa" => options.ssaa = number()?,
            "--shadow-res" => options.shadow_res = number()?,
            "--width" => options.width = number()?,
            "--height" => options.height = number()?,
            "--json" => options.json = true,
            "--dot" => options.dot = Some(args.next().ok_or("--dot needs a file")?),
            other => return Err(format!("unknown option '{other}'")),
        }
    }
    Ok(options)
}

fn declare_frame(options: &Options) -> RenderGraph<()> {
    let mut graph = RenderGraph::new();
    let s = options.ssaa as f32;
    let at_ssaa = |format| ImageDesc::output_relative(format, s);
    let albedo = graph.create_image("albedo", at_ssaa(vk::Format::R8G8B8A8_UNORM));
    let normal = graph.create_image("normal", at_ssaa(vk::Format::R16G16B16A16_SFLOAT));
    let material = graph.create_image("material", at_ssaa(vk::Format::R8G8_UNORM));
    let depth = graph.create_image("depth", at_ssaa(vk::Format::D32_SFLOAT));
    let mut hdr = graph.create_image("hdr", at_ssaa(vk::Format::R16G16B16A16_SFLOAT));
    let swapchain = graph.import_image(
        "swapchain",
        ImageDesc::output_relative(vk::Format::B8G8R8A8_SRGB, 1.0),
        ImageState {
            layout: vk::ImageLayout::UNDEFINED,
            stage: S::COLOR_ATTACHMENT_OUTPUT,
            access: vk::AccessFlags2::NONE,
        },
        ImageState {
            layout: vk::ImageLayout::PRESENT_SRC_KHR,
            stage: S::NONE,
            access: vk::AccessFlags2::NONE,
        },
    );
    let clear = LoadOp::Clear(ClearValue::Color([0.0; 4]));

    let mut gbuffer = graph.add_pass("gbuffer", PassKind::Graphics);
    let albedo = gbuffer.write_color(albedo, clear);
    let normal = gbuffer.write_color(normal, clear);
    let material = gbuffer.write_color(material, clear);
    let depth = gbuffer.write_depth(depth, LoadOp::Clear(ClearValue::Depth(1.0)));
    drop(gbuffer);

    let batches = options.lights.div_ceil(options.batch);
    for batch in 0..batches {
        let first = batch * options.batch;
        let lights = first..(first + options.batch).min(options.lights);
        let shadow_maps: Vec<ImageHandle> = lights
            .map(|light| {
                let desc = ImageDesc::absolute(
                    vk::Format::D32_SFLOAT,
                    options.shadow_res,
                    options.shadow_res,
                );
                let map = graph.create_image(&format!("shadow{light}"), desc);
                let mut pass = graph.add_pass(&format!("shadow{light}"), PassKind::Graphics);
                pass.write_depth(map, LoadOp::Clear(ClearValue::Depth(1.0)))
            })
            .collect();
        let mut pass = graph.add_pass(&format!("light_batch{batch}"), PassKind::Graphics);
        for image in [&albedo, &normal, &material, &depth] {
            pass.read_sampled(image, S::FRAGMENT_SHADER);
        }
        pass.read_depth(&depth);
        for map in &shadow_maps {
            pass.read_sampled(map, S::FRAGMENT_SHADER);
        }
        let load = if batch == 0 { clear } else { LoadOp::Load };
        hdr = pass.write_color(hdr, load);
    }

    let mut background = graph.add_pass("background", PassKind::Graphics);
    background.read_depth(&depth);
    let hdr = background.write_color(hdr, LoadOp::Load);
    drop(background);

    // Glow: bright pass and blur at 1/2, 1/4, 1/8 of the output, summed back up.
    let mut source = hdr.clone();
    let mut levels = Vec::new();
    for (level, scale) in [0.5f32, 0.25, 0.125].into_iter().enumerate() {
        let desc = ImageDesc::output_relative(vk::Format::R16G16B16A16_SFLOAT, scale);
        let target = graph.create_image(&format!("glow{level}"), desc);
        let mut pass = graph.add_pass(&format!("glow_down{level}"), PassKind::Compute);
        pass.read_sampled(&source, S::COMPUTE_SHADER);
        let target = pass.write_storage(target, S::COMPUTE_SHADER);
        drop(pass);
        levels.push(target.clone());
        source = target;
    }
    let glow = graph.create_image(
        "glow",
        ImageDesc::output_relative(vk::Format::R16G16B16A16_SFLOAT, 0.5),
    );
    let mut up = graph.add_pass("glow_up", PassKind::Compute);
    for level in &levels {
        up.read_sampled(level, S::COMPUTE_SHADER);
    }
    let glow = up.write_storage(glow, S::COMPUTE_SHADER);
    drop(up);

    let resolved = graph.create_image(
        "resolved",
        ImageDesc::output_relative(vk::Format::R16G16B16A16_SFLOAT, 1.0),
    );
    let mut resolve = graph.add_pass("resolve", PassKind::Compute);
    resolve.read_sampled(&hdr, S::COMPUTE_SHADER);
    resolve.read_sampled(&glow, S::COMPUTE_SHADER);
    let resolved = resolve.write_storage(resolved, S::COMPUTE_SHADER);
    drop(resolve);

    let mut tonemap = graph.add_pass("tonemap", PassKind::Graphics);
    tonemap.read_sampled(&resolved, S::FRAGMENT_SHADER);
    let swapchain = tonemap.write_color(swapchain, LoadOp::DontCare);
    drop(tonemap);
    graph
        .add_pass("present", PassKind::Graphics)
        .present(swapchain);
    graph
}

fn main() {
    let options = match parse_options() {
        Ok(options) => options,
        Err(message) => {
            eprintln!("horsch_frame: {message}");
            std::process::exit(2);
        }
    };
    let compile_options = CompileOptions::new(options.width, options.height);
    let plan = match declare_frame(&options).compile(&compile_options) {
        Ok(compiled) => compiled.plan,
        Err(error) => {
            eprintln!("horsch_frame: {error}");
            std::process::exit(1);
        }
    };
    let runs = 20;
    let started = Instant::now();
    for _ in 0..runs {
        let _ = declare_frame(&options).compile(&compile_options);
    }
    let per_frame = started.elapsed() / runs;
    if options.json {
        println!("{}", plan.to_json());
    } else {
        let barriers: usize = plan.passes.iter().map(|p| p.image_barriers.len()).sum();
        let mib = |bytes: u64| bytes as f64 / (1024.0 * 1024.0);
        println!(
            "{} passes ({} culled), {} images, {} image barriers; declare+compile {:.3} ms",
            plan.passes.len(),
            plan.culled.len(),
            plan.images.len(),
            barriers,
            per_frame.as_secs_f64() * 1e3
        );
        println!(
            "transient memory: {:.1} MiB aliased, {:.1} MiB unaliased",
            mib(plan.memory.aliased_bytes),
            mib(plan.memory.unaliased_bytes)
        );
    }
    if let Some(path) = options.dot {
        if let Err(error) = std::fs::write(&path, plan.to_dot(None)) {
            eprintln!("horsch_frame: cannot write '{path}': {error}");
            std::process::exit(1);
        }
    }
}
