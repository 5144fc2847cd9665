//! Phase 2 of `compile()`: following the versioned handles.

use crate::builder::{Access, Declarations, ResourceKey};
use crate::error::ErrorKind;
use crate::resource::ResourceId;

/// Who produced one version of a resource, and who read it.
#[derive(Clone, Debug, Default)]
pub(crate) struct Version {
    /// `None` for version 0: the initial contents (imported) or nothing (transient).
    pub writer: Option<usize>,
    /// The writer builds on the previous version (Load, read-modify-write, partial write).
    pub writer_keeps_previous: bool,
    /// Passes that use this version without writing it.
    pub readers: Vec<usize>,
}

/// For every resource, its versions in order.
pub(crate) struct VersionTable {
    images: Vec<Vec<Version>>,
    buffers: Vec<Vec<Version>>,
}

impl VersionTable {
    pub fn of(&self, key: ResourceKey) -> &[Version] {
        match key {
            ResourceKey::Image(id) => &self.images[id.0 as usize],
            ResourceKey::Buffer(id) => &self.buffers[id.0 as usize],
        }
    }

    fn of_mut(&mut self, key: ResourceKey) -> &mut Vec<Version> {
        match key {
            ResourceKey::Image(id) => &mut self.images[id.0 as usize],
            ResourceKey::Buffer(id) => &mut self.buffers[id.0 as usize],
        }
    }

    pub fn all(&self) -> impl Iterator<Item = &Vec<Version>> {
        self.images.iter().chain(&self.buffers)
    }
}

/// Follows the handles in declaration order. A write must consume the newest version (else
/// two passes write one version); a read must name the newest version, unless its own pass is
/// the one that superseded it (read-modify-write).
pub(crate) fn link_versions(declared: &Declarations) -> Result<VersionTable, ErrorKind> {
    let initial = || vec![Version::default()];
    let mut table = VersionTable {
        images: declared.images.iter().map(|_| initial()).collect(),
        buffers: declared.buffers.iter().map(|_| initial()).collect(),
    };
    for (pass, decl) in declared.passes.iter().enumerate() {
        if let Some(access) = decl.accesses.iter().find(|a| a.is_foreign(declared)) {
            let resource = ResourceId(access.resource.index() as u32);
            return Err(ErrorKind::ForeignHandle {
                pass: decl.name.clone(),
                resource,
            });
        }
        // Writes first, so a read of the version this pass replaces is seen as its own.
        let (writes, reads): (Vec<&Access>, Vec<&Access>) =
            decl.accesses.iter().partition(|a| a.usage.writes());
        for access in writes {
            link_write(declared, &mut table, pass, access)?;
        }
        for access in reads {
            link_read(declared, &mut table, pass, access)?;
        }
    }
    Ok(table)
}

/// The versions of the accessed resource and the index of the accessed one; an error if no
/// pass has produced that version yet (a pass builder that was never finished).
fn accessed_version<'t>(
    declared: &Declarations,
    table: &'t mut VersionTable,
    pass: usize,
    access: &Access,
) -> Result<(&'t mut Vec<Version>, usize), ErrorKind> {
    let versions = table.of_mut(access.resource);
    let version = access.version as usize;
    if version >= versions.len() {
        return Err(ErrorKind::UnknownVersion {
            pass: declared.passes[pass].name.clone(),
            resource: declared.name_of(access.resource).to_owned(),
            version: access.version,
        });
    }
    Ok((versions, version))
}

fn link_write(
    declared: &Declarations,
    table: &mut VersionTable,
    pass: usize,
    access: &Access,
) -> Result<(), ErrorKind> {
    let name = |p: usize| declared.passes[p].name.clone();
    let resource = declared.name_of(access.resource).to_owned();
    let (versions, version) = accessed_version(declared, table, pass, access)?;
    let newest = versions.len() - 1;
    if version < newest {
        return match versions[version + 1].writer {
            Some(first) if first == pass => Err(ErrorKind::IncompatibleUsage {
                pass: name(pass),
                resource,
                problem: format!("version {} is written twice", access.version),
            }),
            first => Err(ErrorKind::TwoWriters {
                resource,
                version: access.version + 1,
                first: first.map_or_else(|| "<none>".into(), name),
                second: name(pass),
            }),
        };
    }
    if access.usage.needs_contents()
        && versions[version].writer.is_none()
        && !declared.is_imported(access.resource)
    {
        return Err(ErrorKind::LoadBeforeWrite {
            pass: name(pass),
            resource,
        });
    }
    versions.push(Version {
        writer: Some(pass),
        writer_keeps_previous: access.usage.keeps_contents(),
        readers: Vec::new(),
    });
    Ok(())
}

fn link_read(
    declared: &Declarations,
    table: &mut VersionTable,
    pass: usize,
    access: &Access,
) -> Result<(), ErrorKind> {
    let name = |p: usize| declared.passes[p].name.clone();
    let resource = declared.name_of(access.resource).to_owned();
    let (versions, version) = accessed_version(declared, table, pass, access)?;
    let newest = versions.len() - 1;
    if version < newest {
        let next = &mut versions[version + 1];
        return match next.writer {
            Some(writer) if writer == pass => {
                next.writer_keeps_previous = true;
                Ok(())
            }
            writer => Err(ErrorKind::StaleVersion {
                pass: name(pass),
                resource,
                version: access.version,
                superseded_by: writer.map_or_else(|| "<none>".into(), name),
            }),
        };
    }
    if versions[version].writer.is_none() && !declared.is_imported(access.resource) {
        return Err(ErrorKind::ReadBeforeWrite {
            pass: name(pass),
            resource,
        });
    }
    let readers = &mut versions[version].readers;
    if readers.last() != Some(&pass) {
        readers.push(pass);
    }
    Ok(())
}
