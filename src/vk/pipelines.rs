//! The owner of every pipeline ([`Pipelines`]): built once per description, each shader file
//! compiled once, rebuilt selectively when the shaders are reloaded from a folder, destroyed
//! together.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use anyhow::Result;

use super::context::Context;
use super::pipeline::{build, Pipeline, PipelineDesc, Stages};
use super::shaders;

/// Every pipeline of the renderer, by description.
#[derive(Default)]
pub struct Pipelines {
    built: Vec<Built>,
    /// Compile the shaders from this folder instead of using the built-in SPIR-V
    /// (`shaders::spirv`).
    shader_dir: Option<PathBuf>,
    /// Each shader file's SPIR-V, compiled once for all the pipelines that use it (the
    /// pipelines outnumber the files: a reload from source compiles each once).
    spirv: HashMap<String, Compiled>,
    /// During a shader reload: the SPIR-V in use, taken over for files whose source is
    /// unchanged (compiling every file costs 1.5 s here; one file a tenth of that).
    spirv_in_use: HashMap<String, Compiled>,
    /// During a shader reload ([`Pipelines::reloading`]): the pipelines in use that were not
    /// taken over (yet). Those whose description and SPIR-V are unchanged are taken over
    /// instead of being built again; what is left is replaced.
    in_use: Vec<Built>,
}

/// One shader file's SPIR-V and, when compiled from a folder, the hash of its source
/// (`shaders::source_hash`).
#[derive(Clone)]
struct Compiled {
    source_hash: Option<u64>,
    words: Vec<u32>,
}

/// One pipeline, with what it was built from.
#[derive(Clone)]
struct Built {
    /// The description as text: every field, so equal text is an equal pipeline.
    key: String,
    stages: Stages,
    pipeline: Pipeline,
    /// During a reload: taken over from the set in use (which still owns it until the reload
    /// is finished).
    taken_over: bool,
}

impl Pipelines {
    /// Pipelines whose shaders are compiled from `dir` (a `shaders/` folder).
    pub fn from_shader_dir(dir: &Path) -> Pipelines {
        Pipelines {
            shader_dir: Some(dir.to_path_buf()),
            ..Pipelines::default()
        }
    }

    /// Pipelines compiled from `dir` that take over those of `current` whose shaders did not
    /// change. Once the passes are built, [`Pipelines::finish_reload`] (or, on failure,
    /// [`Pipelines::abandon_reload`]) settles who destroys what.
    pub fn reloading(dir: &Path, current: &Pipelines) -> Pipelines {
        Pipelines {
            in_use: current.built.clone(),
            spirv_in_use: current.spirv.clone(),
            ..Pipelines::from_shader_dir(dir)
        }
    }

    /// The pipeline of `desc`, built on first use. Pipelines are built one after another:
    /// lavapipe builds a pipeline's shaders on its queue's gallium context, which is not
    /// thread-safe (building them on two threads at once most likely crashed a CI run once).
    pub fn get(&mut self, ctx: &Context, desc: &PipelineDesc) -> Result<Pipeline> {
        let key = format!("{desc:?}");
        if let Some(built) = self.built.iter().find(|b| b.key == key) {
            return Ok(built.pipeline);
        }
        let stages = Stages {
            vertex: self.spirv(desc.vertex_shader)?,
            fragment: desc.fragment_shader.map(|f| self.spirv(f)).transpose()?,
        };
        if let Some(dir) = shaders::source_dir(self.shader_dir.as_deref()) {
            stages.check_bindings_as_built_in(desc, &dir)?;
        }
        // A pipeline in use with the same description and SPIR-V is taken over: it leaves
        // `in_use`, so what is left there at the end is what the reload replaced.
        let unchanged = (self.in_use.iter()).position(|b| b.key == key && b.stages == stages);
        let built = match unchanged {
            Some(index) => Built {
                taken_over: true,
                ..self.in_use.swap_remove(index)
            },
            None => Built {
                pipeline: {
                    log::debug!("building the pipeline {}", desc.name);
                    build(ctx, desc, &stages)?
                },
                key,
                stages,
                taken_over: false,
            },
        };
        let pipeline = built.pipeline;
        self.built.push(built);
        Ok(pipeline)
    }

    /// After a reload that built every pass, which replaces `old` (the set in use until now):
    /// destroys the pipelines of `old` that were not taken over (the GPU must be done with
    /// them). Returns how many pipelines the reload built anew.
    pub fn finish_reload(&mut self, ctx: &Context, mut old: Pipelines) -> usize {
        // `old` owned nothing that is not either taken over (now owned here) or replaced.
        old.built.clear();
        let mut replaced = Pipelines {
            built: std::mem::take(&mut self.in_use),
            ..Pipelines::default()
        };
        replaced.destroy(ctx);
        self.spirv_in_use.clear();
        let rebuilt = self.built.iter().filter(|b| !b.taken_over).count();
        for built in &mut self.built {
            built.taken_over = false;
        }
        rebuilt
    }

    /// After a reload that failed: destroys what it built anew and leaves the pipelines in use
    /// (also those it had taken over) to their owner.
    pub fn abandon_reload(mut self, ctx: &Context) {
        self.in_use.clear();
        self.built.retain(|b| !b.taken_over);
        self.destroy(ctx);
    }

    /// The SPIR-V of shader file `name`, compiled (or looked up) once.
    fn spirv(&mut self, name: &str) -> Result<Vec<u32>> {
        if let Some(compiled) = self.spirv.get(name) {
            return Ok(compiled.words.clone());
        }
        let dir = shaders::source_dir(self.shader_dir.as_deref());
        let source_hash = dir
            .as_deref()
            .map(|dir| shaders::source_hash(name, dir))
            .transpose()?;
        let unchanged = self
            .spirv_in_use
            .get(name)
            .filter(|c| source_hash.is_some() && c.source_hash == source_hash);
        let words = match unchanged {
            Some(compiled) => compiled.words.clone(),
            None => shaders::spirv(name, dir.as_deref())?,
        };
        let compiled = Compiled {
            source_hash,
            words: words.clone(),
        };
        self.spirv.insert(name.to_owned(), compiled);
        Ok(words)
    }

    /// How many distinct pipelines were built.
    pub fn len(&self) -> usize {
        self.built.len()
    }

    pub fn is_empty(&self) -> bool {
        self.built.is_empty()
    }

    /// Destroys every pipeline (the GPU must be done with them).
    pub fn destroy(&mut self, ctx: &Context) {
        debug_assert!(
            self.in_use.is_empty(),
            "a reload's pipelines destroyed before the reload was finished or abandoned"
        );
        for Built { pipeline: p, .. } in self.built.drain(..) {
            unsafe {
                ctx.device.destroy_pipeline(p.pipeline, None);
                ctx.device.destroy_pipeline_layout(p.layout, None);
                ctx.device.destroy_descriptor_set_layout(p.set_layout, None);
            }
        }
    }
}
