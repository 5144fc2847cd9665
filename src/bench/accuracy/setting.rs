//! One curve of the sweep: the settings it renders with besides the number of lights, and
//! its label in the CSV (`median-cut, SSAA 2, maps 32`).

use std::fmt::Write as _;

use anyhow::{anyhow, bail, Result};

use crate::env::Method;

/// How one curve renders, besides the number of lights. `None`: the scene's own value.
#[derive(Clone, Debug, PartialEq)]
pub(in crate::bench) struct Setting {
    pub(in crate::bench) method: Method,
    pub(in crate::bench) batch: Option<u32>,
    pub(in crate::bench) shadow_res: Option<u32>,
    pub(in crate::bench) ssaa: Option<u32>,
    /// At most this many shadow maps (lights beyond share them).
    pub(in crate::bench) shadow_maps: Option<u32>,
    /// The mean of this many frames (`render --accumulate`); with `converged`, at most this
    /// many.
    pub(in crate::bench) accumulate: Option<u32>,
    /// A mean of frames until it has converged, as a plain `render` makes it
    /// (`accumulate::Convergence`; at most `accumulate` frames, else the render's 64).
    pub(in crate::bench) converged: bool,
    /// Pre-filtered shadow maps (`--shadow-filter moments`) instead of PCF.
    pub(in crate::bench) moments: bool,
    /// Every shadow map looked up at every pixel (`--no-shadow-culling`).
    pub(in crate::bench) no_culling: bool,
}

impl Setting {
    pub(in crate::bench) fn of(method: Method) -> Setting {
        Setting {
            method,
            batch: None,
            shadow_res: None,
            ssaa: None,
            shadow_maps: None,
            accumulate: None,
            converged: false,
            moments: false,
            no_culling: false,
        }
    }

    pub(in crate::bench) fn label(&self) -> String {
        let mut label = self.method.name().to_owned();
        if let Some(b) = self.batch {
            write!(label, ", batch {b}").ok();
        }
        if let Some(r) = self.shadow_res {
            write!(label, ", shadow {r}").ok();
        }
        if let Some(s) = self.ssaa {
            write!(label, ", SSAA {s}").ok();
        }
        if let Some(m) = self.shadow_maps {
            write!(label, ", maps {m}").ok();
        }
        if let Some(k) = self.accumulate {
            write!(label, ", accumulate {k}").ok();
        }
        if self.converged {
            label.push_str(", converged");
        }
        if self.moments {
            label.push_str(", moments");
        }
        if self.no_culling {
            label.push_str(", no culling");
        }
        label
    }

    /// The inverse of [`Setting::label`]:
    /// `method[, batch B][, shadow R][, SSAA S][, maps M][, accumulate K][, converged][,
    /// moments][, no culling]`.
    pub(in crate::bench) fn from_label(label: &str, method: Method) -> Result<Setting> {
        let mut parts = label.split(", ");
        if parts.next() != Some(method.name()) {
            bail!("setting '{label}' does not start with its method {method}");
        }
        let mut setting = Setting::of(method);
        for part in parts {
            if part == "moments" {
                setting.moments = true;
                continue;
            }
            if part == "converged" {
                setting.converged = true;
                continue;
            }
            if part == "no culling" {
                setting.no_culling = true;
                continue;
            }
            let (key, value) = part
                .split_once(' ')
                .ok_or_else(|| anyhow!("setting '{label}': '{part}' is not 'name value'"))?;
            let value: u32 = value
                .parse()
                .map_err(|_| anyhow!("setting '{label}': '{value}' is not a count"))?;
            let slot = match key {
                "batch" => &mut setting.batch,
                "shadow" => &mut setting.shadow_res,
                "SSAA" => &mut setting.ssaa,
                "maps" => &mut setting.shadow_maps,
                "accumulate" => &mut setting.accumulate,
                _ => bail!("setting '{label}': unknown '{key}'"),
            };
            *slot = Some(value);
        }
        Ok(setting)
    }

    /// The scene's own settings with only the method chosen.
    pub(in crate::bench) fn is_plain(&self) -> bool {
        *self == Setting::of(self.method)
    }
}
