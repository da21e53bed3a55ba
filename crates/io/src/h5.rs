//! The HDF5 run file.

use crate::scales;
use crate::IoError;
use hdf5::types::VarLenUnicode;
use ndarray::{s, ArrayView1, ArrayView2};
use std::path::{Path, PathBuf};
use std::str::FromStr;
use stresslet_model::Status;

/// Appends snapshots and diagnostics to `run.h5`, flushing after each append.
pub struct RunWriter {
    /// always `Some` between calls (taken only while the file is reopened)
    file: Option<hdf5::File>,
    path: PathBuf,
    nx: usize,
    names: Vec<String>,
    diag_names: Vec<String>,
    nt: usize,
    nd: usize,
    /// the shape of a snapshot, slowest axis first: `[nx]` on a line, `[ny, nx]` on a plane,
    /// `[nz, ny, nx]` in a box
    shape: Vec<usize>,
    /// bytes kept free on the disk for the final state, checkpoint and summary: an append
    /// that would eat into them is refused (see [`RunWriter::set_reserve`])
    reserve: u64,
    /// whether each snapshot has its own node positions (`/mesh/x`: a moving mesh)
    mesh: bool,
}

pub(crate) fn h5err(path: &Path) -> impl Fn(hdf5::Error) -> IoError + '_ {
    move |error| IoError::Hdf5 {
        path: path.display().to_string(),
        error,
    }
}

/// The error maker for a file that is HDF5 but not what was expected.
fn format_err(path: &Path) -> impl Fn(String) -> IoError + '_ {
    move |message| IoError::Format {
        path: path.display().to_string(),
        message,
    }
}

/// Opens an HDF5 file for reading after checking it is a regular file, with the error maker
/// for a file that is HDF5 but not what was expected.
pub(crate) fn open_checked(
    path: &Path,
) -> Result<(hdf5::File, impl Fn(String) -> IoError + '_), IoError> {
    crate::files::regular_file(path)?;
    check_local_heaps(path)?;
    let file = open_read(path)?;
    let fmt = format_err(path);
    Ok((file, fmt))
}

/// Opens an HDF5 file for reading. A file a running process writes is locked by libhdf5
/// (`unable to lock file, errno = 11`): that is said in words, with the writer's pid from its
/// directory's lock.
pub(crate) fn open_read(path: &Path) -> Result<hdf5::File, IoError> {
    hdf5::File::open(path).map_err(|error| {
        if error.to_string().contains("unable to lock file") {
            let dir = path
                .parent()
                .filter(|d| !d.as_os_str().is_empty())
                .unwrap_or(Path::new("."));
            let holder = crate::files::lock_holder(dir)
                .map(|h| format!("{h}, holding {}", dir.join(crate::LOCK_FILE).display()))
                .unwrap_or_else(|| "another process holds its HDF5 lock".into());
            return IoError::Writing {
                path: path.display().to_string(),
                holder,
            };
        }
        h5err(path)(error)
    })
}

/// Refuses a file with a corrupt local heap before libhdf5 reads it: libhdf5 (1.14.6) follows a
/// local heap's free list without a bound, so a free list that loops (a fuzzed checkpoint of
/// 20 kB) made it allocate until the machine ran out of memory. Every `HEAP` block the file
/// holds (version 0, 8-byte lengths and addresses: what this engine writes) must have a free
/// list that stays inside its data segment and ends within as many links as the segment has
/// room for.
///
/// The file is scanned in blocks (a 3D run's file may be larger than the memory), and the
/// free lists are followed by positioned reads.
fn check_local_heaps(path: &Path) -> Result<(), IoError> {
    scan_local_heaps(path, 1 << 22)
}

/// [`check_local_heaps`] reading blocks of `block` bytes.
fn scan_local_heaps(path: &Path, block: usize) -> Result<(), IoError> {
    use std::os::unix::fs::FileExt;
    let os = |source| IoError::Os {
        path: path.display().to_string(),
        source,
    };
    let file = std::fs::File::open(path).map_err(os)?;
    let len = file.metadata().map_err(os)?.len();
    let corrupt = |at: u64, why: &str| IoError::Format {
        path: path.display().to_string(),
        message: format!("corrupt HDF5 local heap at byte {at}: {why}"),
    };
    // `buf.len()` bytes at `at`, or as many as the file has there
    let read_at = |at: u64, buf: &mut [u8]| -> Result<usize, IoError> {
        let mut got = 0;
        while got < buf.len() {
            match file.read_at(&mut buf[got..], at + got as u64) {
                Ok(0) => break,
                Ok(n) => got += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(os(e)),
            }
        }
        Ok(got)
    };
    let u64_at = |at: u64| -> Result<Option<u64>, IoError> {
        let mut b = [0u8; 8];
        Ok((read_at(at, &mut b)? == 8).then(|| u64::from_le_bytes(b)))
    };
    // the free list's end marker (H5HL_FREE_NULL)
    const FREE_NULL: u64 = 1;
    // a block and the 3 bytes a signature may reach into the next one
    let mut buf = vec![0u8; block.max(1) + 3];
    let mut base = 0u64;
    loop {
        let n = read_at(base, &mut buf)?;
        let mut i = 0;
        while let Some(off) = buf[i..n.max(i)].windows(4).position(|w| w == b"HEAP") {
            let at = base + (i + off) as u64;
            i += off + 4;
            // signature, version 0, 3 reserved bytes, data size, free-list head, data address
            let mut version = [1u8];
            if read_at(at + 4, &mut version)? != 1 || version[0] != 0 {
                continue;
            }
            let (Some(size), Some(mut free), Some(data)) =
                (u64_at(at + 8)?, u64_at(at + 16)?, u64_at(at + 24)?)
            else {
                continue;
            };
            // only a plausible heap header counts (the signature's bytes can occur in raw data)
            if size == 0 || data.saturating_add(size) > len || (free != FREE_NULL && free >= size) {
                continue;
            }
            let links = size / 16 + 1;
            let mut seen = 0u64;
            while free != FREE_NULL {
                seen += 1;
                if seen > links || free.saturating_add(16) > size {
                    return Err(corrupt(at, "its free list loops or leaves the heap"));
                }
                let Some(next) = u64_at(data.saturating_add(free))? else {
                    return Err(corrupt(at, "its free list points past the end of the file"));
                };
                free = next;
            }
        }
        if n < buf.len() {
            return Ok(());
        }
        // the next block starts where a signature could still begin in this one
        base += (n - 3) as u64;
    }
}

/// The dimension scales of a run file's snapshots of `dim` space dimensions, in dataset
/// order: t, (z,) (y,) x.
fn axes(dim: usize) -> Vec<&'static str> {
    let mut v = vec!["/t"];
    v.extend(["/z", "/y", "/x"][3 - dim.clamp(1, 3)..].iter().copied());
    v
}

/// The hyperslab of snapshot `n` of a series whose snapshots have `shape`.
fn snapshot_slab(n: usize, shape: &[usize]) -> hdf5::Hyperslab {
    let mut sel = vec![hdf5::SliceOrIndex::from(n..n + 1)];
    sel.extend(shape.iter().map(|&m| hdf5::SliceOrIndex::from(0..m)));
    hdf5::Hyperslab::from(sel)
}

pub(crate) fn write_str_attr(loc: &hdf5::Location, name: &str, value: &str) -> hdf5::Result<()> {
    let v =
        VarLenUnicode::from_str(value).map_err(|e| hdf5::Error::from(e.to_string().as_str()))?;
    match loc.attr(name) {
        Ok(a) => a.write_scalar(&v),
        Err(_) => loc
            .new_attr::<VarLenUnicode>()
            .shape(())
            .create(name)?
            .write_scalar(&v),
    }
}

/// Run files are written with no raw-data chunk cache: every snapshot goes to the file inside
/// the call that writes it, so a failed write (a full disk) is reported by that call. With
/// libhdf5's default 1 MiB cache the chunks were written later, and a failure there left rows
/// of zeros behind calls that had succeeded.
fn write_options() -> hdf5::FileBuilder {
    let mut b = hdf5::File::with_options();
    b.with_fapl(|p| p.chunk_cache(0, 0, 1.0));
    b
}

impl RunWriter {
    /// Creates the run file of a run on `grid`: `/x` (and `/y` on a plane, `/y` and `/z` in a
    /// box, whose snapshots are then ny × nx planes or nz × ny × nx blocks), the `domain`
    /// attribute (JSON), the field and diagnostic datasets, the scene and the version, status
    /// `running`.
    ///
    /// # Errors
    /// [`IoError::Hdf5`] if the file cannot be created.
    pub fn create(
        path: &Path,
        grid: &stresslet_model::Grid,
        field_names: &[&str],
        diag_names: &[&str],
        scene_toml: &str,
        version: &str,
    ) -> Result<Self, IoError> {
        Self::create_on(
            path,
            grid,
            (field_names, diag_names),
            scene_toml,
            version,
            false,
        )
    }

    /// As [`RunWriter::create`], for a run on a moving mesh: each snapshot's node positions go
    /// to `/mesh/x` (snapshots × nodes, a row per snapshot beside the fields' row, with `/t`
    /// and `/x` as its dimension scales), and `/x` holds the starting grid the nodes were
    /// spread from. The field values of snapshot k are at the nodes `/mesh/x[k]`.
    ///
    /// # Errors
    /// [`IoError::Hdf5`] if the file cannot be created.
    pub fn create_moving(
        path: &Path,
        grid: &stresslet_model::Grid,
        field_names: &[&str],
        diag_names: &[&str],
        scene_toml: &str,
        version: &str,
    ) -> Result<Self, IoError> {
        Self::create_on(
            path,
            grid,
            (field_names, diag_names),
            scene_toml,
            version,
            true,
        )
    }

    /// [`RunWriter::create`] (`mesh`: [`RunWriter::create_moving`]).
    fn create_on(
        path: &Path,
        grid: &stresslet_model::Grid,
        names: (&[&str], &[&str]),
        scene_toml: &str,
        version: &str,
        mesh: bool,
    ) -> Result<Self, IoError> {
        let axes: Vec<&[f64]> = grid.axes().iter().map(Vec::as_slice).collect();
        let w = Self::create_inner(path, &axes, names, scene_toml, version, mesh)?;
        let domain = serde_json::to_string(grid.domain()).unwrap_or_default();
        write_str_attr(w.f()?, "domain", &domain).map_err(h5err(path))?;
        Ok(w)
    }

    /// Whether each snapshot carries its own node positions (`/mesh/x`).
    pub fn has_mesh(&self) -> bool {
        self.mesh
    }

    /// From here on each snapshot has its own nodes: a run on a fixed grid handed over to a
    /// moving mesh. `/mesh/x` is created with a row of the grid's points `x` for each snapshot
    /// so far (where they were computed), and the file's `handoff` attribute says where and
    /// when (`handoff`: one line of JSON).
    ///
    /// # Errors
    /// [`IoError::Hdf5`] on write failure; [`IoError::Format`] if the file has nodes already
    /// or `x` is not the grid's size.
    pub fn begin_mesh(&mut self, x: &[f64], handoff: &str) -> Result<(), IoError> {
        let e = h5err(&self.path);
        let fmt = format_err(&self.path);
        if self.mesh || self.shape.len() != 1 || x.len() != self.nx {
            return Err(fmt(format!(
                "cannot begin a moving mesh of {} nodes on a file of shape {:?}{}",
                x.len(),
                self.shape,
                if self.mesh { " that has one" } else { "" }
            )));
        }
        self.ensure_space(8 * (self.nt * self.nx) as u64)?;
        let (nt, n) = (self.nt, self.nx);
        let f = self.f()?;
        let g = match f.group("mesh") {
            Ok(g) => g,
            Err(_) => f.create_group("mesh").map_err(&e)?,
        };
        let ds = g
            .new_dataset::<f64>()
            .shape([hdf5::Extent::from(0..), hdf5::Extent::from(n)])
            .chunk([1, n])
            .create("x")
            .map_err(&e)?;
        ds.resize([nt, n]).map_err(&e)?;
        for k in 0..nt {
            let view =
                ndarray::ArrayView2::from_shape((1, n), x).map_err(|err| fmt(err.to_string()))?;
            ds.write_slice(view, s![k..k + 1, ..]).map_err(&e)?;
        }
        write_str_attr(
            &g,
            "description",
            "node positions of each snapshot (row k: the nodes of /t[k]); the fields' values are at these nodes",
        )
        .map_err(&e)?;
        write_str_attr(f, "handoff", handoff).map_err(&e)?;
        let dims = self::axes(1);
        let attached: Vec<(String, Vec<&str>)> = self
            .names
            .iter()
            .map(|name| (format!("/fields/{name}"), dims.clone()))
            .chain(std::iter::once(("/mesh/x".to_string(), dims.clone())))
            .collect();
        scales::attach(f, &dims, &attached).map_err(&e)?;
        f.flush().map_err(&e)?;
        self.mesh = true;
        Ok(())
    }

    /// Stamps the file with the identity of the run that writes it (`/run_id`, bytes): a resume
    /// checks it against the checkpoint's, so another run's file is never continued.
    ///
    /// # Errors
    /// [`IoError::Hdf5`] on write failure.
    pub fn set_run_id(&mut self, run_id: &str) -> Result<(), IoError> {
        let e = h5err(&self.path);
        let f = self.f()?;
        if f.dataset("run_id").is_err() {
            crate::checkpoint::write_bytes(f, "run_id", run_id).map_err(&e)?;
            // its own coordinate, so netCDF readers see no dimension without a name
            scales::attach(f, &["/run_id"], &[]).map_err(&e)?;
        }
        f.flush().map_err(&e)
    }

    /// Keeps `bytes` free on the disk: appends that would leave less fail with
    /// [`IoError::DiskFull`] before writing anything, so the last good state, a checkpoint and
    /// the summary still fit.
    pub fn set_reserve(&mut self, bytes: u64) {
        self.reserve = bytes;
    }

    fn ensure_space(&self, bytes: u64) -> Result<(), IoError> {
        let dir = self
            .path
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        // libhdf5 adds chunk-index and heap metadata to each append
        crate::files::ensure_space(dir, bytes.saturating_add(16 * 1024), self.reserve)
    }

    /// [`RunWriter::create_inner`] without a mesh, from bare axes (the tests' files).
    #[cfg(test)]
    fn create_with(
        path: &Path,
        axes: &[&[f64]],
        field_names: &[&str],
        diag_names: &[&str],
        scene_toml: &str,
        version: &str,
    ) -> Result<Self, IoError> {
        Self::create_inner(
            path,
            axes,
            (field_names, diag_names),
            scene_toml,
            version,
            false,
        )
    }

    /// `/x` (and `/y`, `/z`) from `axes`, x first: the snapshots are arrays with the axes
    /// in reverse order (x fastest); and `/mesh/x` when `mesh` (see
    /// [`RunWriter::create_moving`]).
    fn create_inner(
        path: &Path,
        axes: &[&[f64]],
        (field_names, diag_names): (&[&str], &[&str]),
        scene_toml: &str,
        version: &str,
        mesh: bool,
    ) -> Result<Self, IoError> {
        let e = h5err(path);
        let file = write_options().create(path).map_err(&e)?;
        let shape: Vec<usize> = axes.iter().rev().map(|a| a.len()).collect();
        // values per snapshot
        let nx = shape.iter().product();
        for (name, a) in ["x", "y", "z"].into_iter().zip(axes) {
            file.new_dataset::<f64>()
                .shape(a.len())
                .create(name)
                .map_err(&e)?
                .write(&ArrayView1::from(*a))
                .map_err(&e)?;
        }
        file.new_dataset::<f64>()
            .shape(0..)
            .chunk(256)
            .create("t")
            .map_err(&e)?;
        let fields = file.create_group("fields").map_err(&e)?;
        // one chunk per snapshot, resizable along t
        let extents: Vec<hdf5::Extent> = std::iter::once(hdf5::Extent::from(0..))
            .chain(shape.iter().map(|&m| hdf5::Extent::from(m)))
            .collect();
        let chunk: Vec<usize> = std::iter::once(1).chain(shape.iter().copied()).collect();
        for name in field_names {
            fields
                .new_dataset::<f64>()
                .shape(extents.clone())
                .chunk(chunk.clone())
                .create(*name)
                .map_err(&e)?;
        }
        // t and the axes as dimension scales of the fields, so netCDF readers (and ParaView's
        // XDMF reader, through the sidecar) see coordinates
        let dims = self::axes(shape.len());
        let mut attached: Vec<(String, Vec<&str>)> = field_names
            .iter()
            .map(|name| (format!("/fields/{name}"), dims.clone()))
            .collect();
        if mesh {
            let g = file.create_group("mesh").map_err(&e)?;
            g.new_dataset::<f64>()
                .shape(extents.clone())
                .chunk(chunk.clone())
                .create("x")
                .map_err(&e)?;
            write_str_attr(
                &g,
                "description",
                "node positions of each snapshot (row k: the nodes of /t[k]); the fields' values are at these nodes",
            )
            .map_err(&e)?;
            attached.push(("/mesh/x".into(), dims.clone()));
        }
        scales::attach(&file, &dims, &attached).map_err(&e)?;
        // and each series linked at the top, beside its coordinates, where
        // `xarray.open_dataset(run.h5, engine="h5netcdf")` finds both (the same dataset)
        for name in field_names {
            file.link_hard(&format!("fields/{name}"), name)
                .map_err(&e)?;
        }
        // 4096 rows per chunk: fewer chunk-index nodes than 1024 (see `append_diagnostics`)
        // without making small files big
        let diag = file.create_group("diagnostics").map_err(&e)?;
        for name in diag_names {
            diag.new_dataset::<f64>()
                .shape(0..)
                .chunk(4096)
                .create(*name)
                .map_err(&e)?;
        }
        write_str_attr(&file, "scene", scene_toml).map_err(&e)?;
        write_str_attr(&file, "version", version).map_err(&e)?;
        let mut w = Self::assemble(file, path, nx, field_names, diag_names, (0, 0), shape)?;
        w.mesh = mesh;
        Ok(w)
    }

    /// Reopens the run file of an interrupted run to continue it: the snapshots and diagnostic
    /// rows beyond the checkpoint's (`nt`, `nd`) are cut off (a crash after the checkpoint may
    /// have left some) and the status is `running` again.
    ///
    /// # Errors
    /// [`IoError::Format`] if the file does not hold the run the checkpoint belongs to.
    pub fn reopen(
        path: &Path,
        field_names: &[&str],
        diag_names: &[&str],
        nt: usize,
        nd: usize,
        run_id: &str,
    ) -> Result<Self, IoError> {
        let e = h5err(path);
        let fmt = format_err(path);
        crate::files::regular_file(path)?;
        let file = write_options().open_rw(path).map_err(&e)?;
        let nx = file
            .dataset("x")
            .map_err(|_| fmt("not a stresslet run file: no /x dataset".into()))?
            .size();
        let stamped = crate::checkpoint::read_text(&file, "run_id", file_len(path));
        if stamped.as_deref().unwrap_or_default() != run_id {
            return Err(fmt(format!(
                "belongs to run {}, the checkpoint to run {}: not the run of this checkpoint",
                stamped.as_deref().unwrap_or("(unstamped)"),
                if run_id.is_empty() {
                    "(unstamped)"
                } else {
                    run_id
                }
            )));
        }
        let short = |what: &str, have: usize, want: usize| {
            fmt(format!(
                "{what} has {have} entries, the checkpoint needs {want}: not the run of this checkpoint"
            ))
        };
        let t = file.dataset("t").map_err(|_| fmt("no /t dataset".into()))?;
        if t.size() < nt {
            return Err(short("/t", t.size(), nt));
        }
        t.resize(nt).map_err(&e)?;
        let mut nx = nx;
        let mut spatial = vec![nx];
        for name in field_names {
            let ds = file
                .dataset(&format!("fields/{name}"))
                .map_err(|_| fmt(format!("no /fields/{name} dataset")))?;
            let shape = ds.shape();
            let have = shape.first().copied().unwrap_or(0);
            if have < nt {
                return Err(short(&format!("/fields/{name}"), have, nt));
            }
            // (nt, nx), (nt, ny, nx) or (nt, nz, ny, nx)
            spatial = shape[1..].to_vec();
            nx = spatial.iter().product();
            let mut cut = shape.clone();
            cut[0] = nt;
            ds.resize(cut).map_err(&e)?;
        }
        let mesh = match file.dataset("mesh/x") {
            Ok(ds) => {
                let shape = ds.shape();
                let have = shape.first().copied().unwrap_or(0);
                if have < nt {
                    return Err(short("/mesh/x", have, nt));
                }
                ds.resize([nt, shape.get(1).copied().unwrap_or(0)])
                    .map_err(&e)?;
                true
            }
            Err(_) => false,
        };
        for name in diag_names {
            let ds = file
                .dataset(&format!("diagnostics/{name}"))
                .map_err(|_| fmt(format!("no /diagnostics/{name} dataset")))?;
            if ds.size() < nd {
                return Err(short(&format!("/diagnostics/{name}"), ds.size(), nd));
            }
            ds.resize(nd).map_err(&e)?;
        }
        let mut w = Self::assemble(file, path, nx, field_names, diag_names, (nt, nd), spatial)?;
        w.mesh = mesh;
        Ok(w)
    }

    /// The writer over an open file with `counts = (snapshots, diagnostic rows)` written.
    fn assemble(
        file: hdf5::File,
        path: &Path,
        nx: usize,
        field_names: &[&str],
        diag_names: &[&str],
        counts: (usize, usize),
        shape: Vec<usize>,
    ) -> Result<Self, IoError> {
        // a created or reopened file says it is being written
        let e = h5err(path);
        write_str_attr(&file, "status", Status::Running.as_str()).map_err(&e)?;
        file.flush().map_err(&e)?;
        Ok(RunWriter {
            file: Some(file),
            path: path.to_path_buf(),
            nx,
            names: field_names.iter().map(|s| s.to_string()).collect(),
            diag_names: diag_names.iter().map(|s| s.to_string()).collect(),
            nt: counts.0,
            nd: counts.1,
            shape,
            reserve: 0,
            mesh: false,
        })
    }

    fn f(&self) -> Result<&hdf5::File, IoError> {
        self.file.as_ref().ok_or_else(|| IoError::Format {
            path: self.path.display().to_string(),
            message: "the run file was closed after a failed reopen".into(),
        })
    }

    /// Number of snapshots written.
    pub fn snapshots(&self) -> usize {
        self.nt
    }

    /// Number of diagnostic rows written.
    pub fn diagnostic_rows(&self) -> usize {
        self.nd
    }

    /// The snapshot times written so far (`/t`).
    ///
    /// # Errors
    /// [`IoError::Hdf5`] on read failure.
    pub fn times(&self) -> Result<Vec<f64>, IoError> {
        let e = h5err(&self.path);
        let t: Vec<f64> = self.f()?.dataset("t").map_err(&e)?.read_raw().map_err(&e)?;
        Ok(t.into_iter().take(self.nt).collect())
    }

    /// Appends one snapshot (`fields[f]` has nx values).
    ///
    /// # Errors
    /// [`IoError::Hdf5`] on write failure.
    pub fn append_snapshot(&mut self, t: f64, fields: &[Vec<f64>]) -> Result<(), IoError> {
        self.append_snapshot_on(t, fields, None)
    }

    /// Appends one snapshot with the node positions it was computed on (`mesh`: required by,
    /// and only by, a file made by [`RunWriter::create_moving`]).
    ///
    /// # Errors
    /// [`IoError::Hdf5`] on write failure; [`IoError::Format`] when the nodes are missing, not
    /// wanted, or of the wrong count.
    pub fn append_snapshot_on(
        &mut self,
        t: f64,
        fields: &[Vec<f64>],
        mesh: Option<&[f64]>,
    ) -> Result<(), IoError> {
        let e = h5err(&self.path);
        let fmt = format_err(&self.path);
        match (self.mesh, mesh) {
            (true, Some(x)) if x.len() == self.nx => {}
            (true, Some(x)) => {
                return Err(fmt(format!(
                    "a snapshot on {} nodes, the file holds {} a snapshot",
                    x.len(),
                    self.nx
                )))
            }
            (true, None) => {
                return Err(fmt(
                    "a snapshot without its node positions in a moving-mesh run file".into(),
                ))
            }
            (false, Some(_)) => {
                return Err(fmt(
                    "node positions for a run file on a fixed grid (made without /mesh/x)".into(),
                ))
            }
            (false, None) => {}
        }
        let rows = 1 + self.nx * (self.names.len() + usize::from(self.mesh));
        self.ensure_space(8 * rows as u64)?;
        let n = self.nt;
        if let Some(x) = mesh {
            let ds = self.f()?.dataset("mesh/x").map_err(&e)?;
            ds.resize([n + 1, self.nx]).map_err(&e)?;
            let view = ndarray::ArrayView2::from_shape((1, self.nx), x).map_err(|err| {
                IoError::Format {
                    path: self.path.display().to_string(),
                    message: err.to_string(),
                }
            })?;
            ds.write_slice(view, s![n..n + 1, ..]).map_err(&e)?;
        }
        // the fields first, then the time: a reader that trusts /t never sees a time whose
        // fields were not written
        for (name, f) in self.names.iter().zip(fields) {
            let ds = self.f()?.dataset(&format!("fields/{name}")).map_err(&e)?;
            let rows: Vec<usize> = std::iter::once(n + 1)
                .chain(self.shape.iter().copied())
                .collect();
            ds.resize(rows.clone()).map_err(&e)?;
            let mut one = rows;
            one[0] = 1;
            let view = ndarray::ArrayViewD::from_shape(ndarray::IxDyn(&one), f).map_err(|err| {
                IoError::Format {
                    path: self.path.display().to_string(),
                    message: err.to_string(),
                }
            })?;
            ds.write_slice(view, snapshot_slab(n, &self.shape))
                .map_err(&e)?;
        }
        let tds = self.f()?.dataset("t").map_err(&e)?;
        tds.resize(n + 1).map_err(&e)?;
        tds.write_slice(&[t], s![n..n + 1]).map_err(&e)?;
        self.nt += 1;
        self.f()?.flush().map_err(&e)
    }

    /// Appends diagnostic rows: `columns[i]` holds the values of `diag_names[i]`.
    ///
    /// # Errors
    /// [`IoError::Hdf5`] on write failure.
    pub fn append_diagnostics(&mut self, columns: &[Vec<f64>]) -> Result<(), IoError> {
        let e = h5err(&self.path);
        let add = columns.first().map_or(0, Vec::len);
        if add == 0 {
            return Ok(());
        }
        self.ensure_space(8 * (add * columns.len()) as u64)?;
        let n = self.nd;
        for (name, col) in self.diag_names.iter().zip(columns) {
            let ds = self
                .f()?
                .dataset(&format!("diagnostics/{name}"))
                .map_err(&e)?;
            ds.resize(n + add).map_err(&e)?;
            ds.write_slice(col.as_slice(), s![n..n + add]).map_err(&e)?;
        }
        self.nd += add;
        self.f()?.flush().map_err(&e)?;
        // HDF5 keeps the chunk-index nodes it has touched in its metadata cache (~25 KiB per
        // dataset per 64 chunks, up to 32 MiB): reopening the file every 2^18 rows drops
        // them, so the memory of a long run stays flat
        if n >> 18 != self.nd >> 18 {
            // the library shares one file object between handles: close, then reopen
            if let Some(f) = self.file.take() {
                f.close().map_err(&e)?;
            }
            self.file = Some(write_options().open_rw(&self.path).map_err(&e)?);
        }
        Ok(())
    }

    /// Writes the last good state to `/final` and the final status attribute; `extra` adds
    /// datasets of the same shape beside the fields (a free cell's displacement `ux`, `uy`).
    ///
    /// # Errors
    /// [`IoError::Hdf5`] on write failure.
    pub fn finish(
        &mut self,
        t: f64,
        fields: &[Vec<f64>],
        extra: &[(&str, &[f64])],
        status: Status,
    ) -> Result<(), IoError> {
        let e = h5err(&self.path);
        let g = match self.f()?.group("final") {
            Ok(g) => g,
            Err(_) => self.f()?.create_group("final").map_err(&e)?,
        };
        // the last state has the snapshots' shape (ny × nx on a plane, nz × ny × nx in a box)
        let shape = self.shape.clone();
        let named: Vec<(&str, &[f64])> = self
            .names
            .iter()
            .map(String::as_str)
            .zip(fields.iter().map(Vec::as_slice))
            .chain(extra.iter().copied())
            .collect();
        for &(name, f) in &named {
            if g.dataset(name).is_err() {
                g.new_dataset::<f64>()
                    .shape(shape.as_slice())
                    .create(name)
                    .map_err(&e)?;
            }
            let ds = g.dataset(name).map_err(&e)?;
            let view =
                ndarray::ArrayViewD::from_shape(ndarray::IxDyn(&shape), f).map_err(|err| {
                    IoError::Format {
                        path: self.path.display().to_string(),
                        message: format!("final/{name}: {err}"),
                    }
                })?;
            ds.write(&view).map_err(&e)?;
        }
        // the last state's dimensions are the snapshots' without t
        let dims = axes(self.shape.len());
        let attached: Vec<(String, Vec<&str>)> = self
            .names
            .iter()
            .flat_map(|name| {
                [
                    (format!("/fields/{name}"), dims.clone()),
                    (format!("/final/{name}"), dims[1..].to_vec()),
                ]
            })
            .chain(
                extra
                    .iter()
                    .map(|(name, _)| (format!("/final/{name}"), dims[1..].to_vec())),
            )
            .chain(self.mesh.then(|| ("/mesh/x".to_string(), dims.clone())))
            .collect();
        scales::attach(self.f()?, &dims, &attached).map_err(&e)?;
        if g.attr("t").is_err() {
            g.new_attr::<f64>().shape(()).create("t").map_err(&e)?;
        }
        g.attr("t").map_err(&e)?.write_scalar(&t).map_err(&e)?;
        write_str_attr(self.f()?, "status", status.as_str()).map_err(&e)?;
        self.f()?.flush().map_err(&e)
    }
}

/// One snapshot read back from a run file.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Its time.
    pub t: f64,
    /// Grid coordinates.
    pub x: Vec<f64>,
    /// `(name, values)` per field, in file order.
    pub fields: Vec<(String, Vec<f64>)>,
}

/// Reads snapshot `index` of a run file (negative counts from the end; −1 is the last).
/// `names` lists the fields wanted.
///
/// # Errors
/// [`IoError::Hdf5`] if the file cannot be opened, [`IoError::Format`] if it is not a run file,
/// lacks a field, or has no such snapshot.
pub fn read_snapshot(path: &Path, index: i64, names: &[&str]) -> Result<Snapshot, IoError> {
    let e = h5err(path);
    let fmt = format_err(path);
    crate::files::regular_file(path)?;
    check_local_heaps(path)?;
    let file = open_read(path)?;
    let len = file_len(path);
    let checked = |name: &str, missing: String| -> Result<hdf5::Dataset, IoError> {
        let ds = file.dataset(name).map_err(|_| fmt(missing))?;
        check_numeric(&ds, len).map_err(|m| fmt(format!("/{name} {m}")))?;
        Ok(ds)
    };
    let x: Vec<f64> = checked("x", "not a stresslet run file: no /x dataset".into())?
        .read_raw()
        .map_err(&e)?;
    let t: Vec<f64> = checked("t", "no /t dataset".into())?
        .read_raw()
        .map_err(&e)?;
    let nt = t.len() as i64;
    let i = if index < 0 { nt + index } else { index };
    if nt == 0 || i < 0 || i >= nt {
        return Err(fmt(format!(
            "snapshot index {index} out of range (file has {nt} snapshots)"
        )));
    }
    let i = i as usize;
    let mut fields = vec![];
    for name in names {
        let ds = checked(
            &format!("fields/{name}"),
            format!("no /fields/{name} dataset"),
        )?;
        let shape = ds.shape();
        if shape.len() == 3 || shape.len() == 4 {
            return Err(fmt(format!(
                "/fields/{name} holds {} snapshots ({}); a snapshot on a line (nt, nx) is needed here",
                if shape.len() == 3 { "a plane's" } else { "a box's" },
                if shape.len() == 3 { "nt, ny, nx" } else { "nt, nz, ny, nx" }
            )));
        }
        if shape.len() != 2 || shape[1] != x.len() || shape[0] <= i {
            return Err(fmt(format!(
                "/fields/{name} has shape {shape:?}, expected (nt >= {}, {})",
                i + 1,
                x.len()
            )));
        }
        let row = ds.read_slice_1d::<f64, _>(s![i, ..]).map_err(&e)?;
        fields.push((name.to_string(), row.to_vec()));
    }
    Ok(Snapshot { t: t[i], x, fields })
}

/// A run file's `/final` group: the last good state.
#[derive(Debug, Clone, PartialEq)]
pub struct LastState {
    /// its time
    pub t: f64,
    /// `(name, values)` per dataset: the fields, and a free cell's displacement `ux`, `uy`
    pub fields: Vec<(String, Vec<f64>)>,
}

impl LastState {
    /// A dataset by name.
    pub fn field(&self, name: &str) -> Option<&[f64]> {
        self.fields
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }
}

/// A whole run file read back: every snapshot and every diagnostic column.
#[derive(Debug, Clone, PartialEq)]
pub struct RunData {
    /// grid
    pub x: Vec<f64>,
    /// snapshot times
    pub t: Vec<f64>,
    /// `(name, snapshots)` per field, `snapshots[k][j]`
    pub fields: Vec<(String, Vec<Vec<f64>>)>,
    /// `(name, values)` per diagnostic column
    pub diagnostics: Vec<(String, Vec<f64>)>,
    /// `/final`, the last good state; `None` while the run has not finished
    pub last: Option<LastState>,
    /// the scene TOML stored in the file
    pub scene: String,
    /// the status attribute
    pub status: String,
    /// `/y` of a 2D or 3D run (empty in 1D); snapshots are then row-major ny × nx
    pub y: Vec<f64>,
    /// `/z` of a 3D run (empty otherwise); snapshots are then row-major nz × ny × nx
    pub z: Vec<f64>,
    /// The run's domain (`None` in files written before it was recorded).
    pub domain: Option<stresslet_model::Domain>,
    /// On a moving mesh (`/mesh/x`), each snapshot's node positions, `mesh[k][j]` (empty on a
    /// fixed grid, or when the snapshots were not read).
    pub mesh: Vec<Vec<f64>>,
    /// Whether the run is on a moving mesh (the file has `/mesh/x`).
    pub moving: bool,
}

impl RunData {
    /// A moving-mesh run's snapshots resampled onto `m` equally spaced points of its periodic
    /// line (linear between the nodes: what a picture of the whole line can show), as a run on
    /// that fixed grid; `None` for a run on a fixed grid, or whose line length is not known.
    pub fn on_uniform_grid(&self, m: usize) -> Option<RunData> {
        if !self.moving || self.mesh.len() != self.t.len() || m == 0 {
            return None;
        }
        let l = self.domain?.periods().first().copied().flatten()?;
        let xs: Vec<f64> = (0..m).map(|j| j as f64 * l / m as f64).collect();
        let fields = self
            .fields
            .iter()
            .map(|(name, snaps)| {
                let resampled = snaps
                    .iter()
                    .zip(&self.mesh)
                    .map(|(u, nodes)| resample_periodic(nodes, u, l, &xs))
                    .collect();
                (name.clone(), resampled)
            })
            .collect();
        Some(RunData {
            x: xs,
            fields,
            mesh: vec![],
            moving: false,
            ..self.clone()
        })
    }

    /// Whether the run lies on a plane (its recorded domain; older files: a `/y` axis).
    pub fn is_plane(&self) -> bool {
        self.domain.map_or(!self.y.is_empty(), |d| d.dim() == 2)
    }

    /// A field's snapshots by name.
    pub fn field(&self, name: &str) -> Option<&[Vec<f64>]> {
        self.fields
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }

    /// A diagnostic column by name.
    pub fn diagnostic(&self, name: &str) -> Option<&[f64]> {
        self.diagnostics
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }
}

/// Checks a dataset from an untrusted file before reading it: a numeric type, and a logical
/// size the file can hold (a corrupted header may claim any shape, and the read would try to
/// allocate it). Files this engine writes never hold unallocated chunks.
pub(crate) fn check_numeric(ds: &hdf5::Dataset, file_len: u64) -> Result<(), String> {
    use hdf5::types::TypeDescriptor as TD;
    let td = ds
        .dtype()
        .and_then(|d| d.to_descriptor())
        .map_err(|e| format!("unreadable datatype: {e}"))?;
    let elem = match td {
        TD::Float(_) | TD::Integer(_) | TD::Unsigned(_) => td.size() as u64,
        other => return Err(format!("holds {other:?}, not numbers")),
    };
    let bytes = (ds.size() as u64).saturating_mul(elem);
    if bytes > file_len {
        return Err(format!(
            "claims shape {:?} ({bytes} bytes) in a file of {file_len} bytes: corrupt",
            ds.shape()
        ));
    }
    Ok(())
}

pub(crate) fn file_len(path: &Path) -> u64 {
    std::fs::metadata(path).map_or(0, |m| m.len())
}

pub(crate) fn read_str_attr(loc: &hdf5::Location, name: &str) -> Option<String> {
    loc.attr(name)
        .ok()?
        .read_scalar::<VarLenUnicode>()
        .ok()
        .map(|s| s.as_str().to_string())
}

/// Reads a complete run file (the snapshots that were complete when it was last flushed).
///
/// # Errors
/// [`IoError::Hdf5`] if the file cannot be opened, [`IoError::Format`] if it is not a run file.
pub fn read_run(path: &Path) -> Result<RunData, IoError> {
    read_run_with(path, true)
}

/// [`read_run`] without the snapshots: the axes, times, diagnostics, final state and
/// attributes, and each field by name with no snapshots. A box run's series need not fit in
/// memory: read its snapshots one at a time with [`RunFrames`].
///
/// # Errors
/// As [`read_run`].
pub fn read_run_header(path: &Path) -> Result<RunData, IoError> {
    read_run_with(path, false)
}

fn read_run_with(path: &Path, snapshots: bool) -> Result<RunData, IoError> {
    let (file, _) = open_checked(path)?;
    read_opened(&file, path, snapshots)
}

/// [`read_run`] (or [`read_run_header`]) of a file opened and checked by [`open_checked`].
fn read_opened(file: &hdf5::File, path: &Path, snapshots: bool) -> Result<RunData, IoError> {
    let e = h5err(path);
    let fmt = format_err(path);
    let read1 = |name: &str| -> Result<Vec<f64>, IoError> {
        file.dataset(name)
            .map_err(|_| fmt(format!("not a stresslet run file: no /{name} dataset")))?
            .read_raw()
            .map_err(&e)
    };
    let x = read1("x")?;
    let t = read1("t")?;
    let (y, z) = (read_axis(file, "y", path)?, read_axis(file, "z", path)?);
    let mut fields = vec![];
    let group = file
        .group("fields")
        .map_err(|_| fmt("not a stresslet run file: no /fields group".into()))?;
    for name in group.member_names().map_err(&e)? {
        let ds = group.dataset(&name).map_err(&e)?;
        let shape = ds.shape();
        if let Some(snap) = shape.get(1..) {
            check_axes(path, &name, snap, &y, &z)?;
        }
        // 2D runs: nt × ny × nx, 3D runs nt × nz × ny × nx, returned flattened row-major per
        // snapshot
        let plane = match shape.as_slice() {
            [_, nx] if *nx == x.len() => *nx,
            [_, ny, nx] if *nx == x.len() => ny * nx,
            [_, nz, ny, nx] if *nx == x.len() => nz * ny * nx,
            _ => {
                return Err(fmt(format!(
                    "/fields/{name} has shape {shape:?}, expected (nt, {}), (nt, ny, {}) or (nt, nz, ny, {})",
                    x.len(),
                    x.len(),
                    x.len()
                )))
            }
        };
        let snaps = if snapshots {
            let nt = shape[0].min(t.len());
            match ds.read_raw::<f64>() {
                Ok(raw) => raw.chunks(plane).take(nt).map(<[f64]>::to_vec).collect(),
                // a run killed during an append: its newest snapshot's chunk can lie beyond
                // the end of the file that the last flush recorded, so the whole series does
                // not read; every snapshot before it does, one at a time
                Err(whole) => {
                    let mut snaps = vec![];
                    for k in 0..nt {
                        match read_frame(&ds, k, &shape[1..]) {
                            Ok(v) => snaps.push(v),
                            Err(_) => break,
                        }
                    }
                    if snaps.is_empty() {
                        return Err(e(whole));
                    }
                    snaps
                }
            }
        } else {
            vec![]
        };
        fields.push((name, snaps));
    }
    let mut t = t;
    if snapshots {
        // a series cut short by an unreadable chunk: every field and /t end with it
        let n = fields.iter().map(|(_, s)| s.len()).min().unwrap_or(t.len());
        t.truncate(n);
        for (_, s) in fields.iter_mut() {
            s.truncate(n);
        }
    } else {
        // the header lists the snapshots a later read can give
        let names: Vec<String> = fields.iter().map(|(n, _)| n.clone()).collect();
        t.truncate(readable_snapshots(&group, &names, t.len()));
    }
    let moving = file.dataset("mesh/x").is_ok();
    let mut mesh = vec![];
    if moving && snapshots {
        let ds = file.dataset("mesh/x").map_err(&e)?;
        check_numeric(&ds, file_len(path)).map_err(|m| fmt(format!("/mesh/x {m}")))?;
        let shape = ds.shape();
        if shape.get(1) != Some(&x.len()) {
            return Err(fmt(format!(
                "/mesh/x has shape {shape:?}, expected (nt, {})",
                x.len()
            )));
        }
        for k in 0..t.len().min(shape[0]) {
            match read_frame(&ds, k, &shape[1..]) {
                Ok(v) => mesh.push(v),
                Err(_) => break,
            }
        }
        // a snapshot without its nodes cannot be placed: the series ends before it
        t.truncate(mesh.len());
        for (_, s) in fields.iter_mut() {
            s.truncate(mesh.len());
        }
    }
    let mut diagnostics = vec![];
    if let Ok(g) = file.group("diagnostics") {
        for name in g.member_names().map_err(&e)? {
            let v: Vec<f64> = g.dataset(&name).map_err(&e)?.read_raw().map_err(&e)?;
            diagnostics.push((name, v));
        }
        let n = diagnostics.iter().map(|(_, v)| v.len()).min().unwrap_or(0);
        for (_, v) in diagnostics.iter_mut() {
            v.truncate(n);
        }
    }
    let last = file.group("final").ok().and_then(|g| {
        let t = g.attr("t").ok()?.read_scalar::<f64>().ok()?;
        let mut out = vec![];
        for name in g.member_names().ok()? {
            let ds = g.dataset(&name).ok()?;
            if check_numeric(&ds, file_len(path)).is_ok() {
                out.push((name, ds.read_raw().ok()?));
            }
        }
        Some(LastState { t, fields: out })
    });
    Ok(RunData {
        x,
        t,
        fields,
        diagnostics,
        last,
        scene: read_str_attr(file, "scene").unwrap_or_default(),
        status: read_str_attr(file, "status").unwrap_or_default(),
        domain: read_str_attr(file, "domain").and_then(|d| serde_json::from_str(&d).ok()),
        y,
        z,
        mesh,
        moving,
    })
}

/// Values `u` at increasing `nodes` of a periodic line of length `l`, linearly interpolated
/// at the points `xs` (in [0, l)).
pub fn resample_periodic(nodes: &[f64], u: &[f64], l: f64, xs: &[f64]) -> Vec<f64> {
    let n = nodes.len().min(u.len());
    if n == 0 {
        return vec![f64::NAN; xs.len()];
    }
    // the nodes from the first one at or after 0, one period long
    let mut pts: Vec<(f64, f64)> = (0..n).map(|j| (nodes[j].rem_euclid(l), u[j])).collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (first, last) = (pts[0], pts[n - 1]);
    let mut ring = Vec::with_capacity(n + 2);
    ring.push((last.0 - l, last.1));
    ring.extend(pts);
    ring.push((first.0 + l, first.1));
    let mut i = 0;
    xs.iter()
        .map(|&x| {
            while i + 2 < ring.len() && ring[i + 1].0 < x {
                i += 1;
            }
            let ((xa, a), (xb, b)) = (ring[i], ring[i + 1]);
            if xb > xa {
                a + (b - a) * ((x - xa) / (xb - xa)).clamp(0.0, 1.0)
            } else {
                a
            }
        })
        .collect()
}

/// A run file opened to read one snapshot of one field at a time: a 3D run's whole series
/// need not fit in memory ([`read_run`] reads everything).
pub struct RunFrames {
    file: hdf5::File,
    path: PathBuf,
    /// `/x`
    pub x: Vec<f64>,
    /// `/y` (empty on a line)
    pub y: Vec<f64>,
    /// `/z` (empty on a line or a plane)
    pub z: Vec<f64>,
    /// the snapshot times (`/t`)
    pub t: Vec<f64>,
    /// the fields, in file order
    pub names: Vec<String>,
    /// whether each snapshot has its own node positions (`/mesh/x`, a moving mesh)
    pub moving: bool,
}

impl RunFrames {
    /// Opens a run file (checked as [`read_run`] checks it) and reads its axes and times.
    ///
    /// # Errors
    /// [`IoError::Hdf5`] if the file cannot be opened, [`IoError::Format`] if it is not a run
    /// file.
    pub fn open(path: &Path) -> Result<Self, IoError> {
        let e = h5err(path);
        let (file, fmt) = open_checked(path)?;
        let len = file_len(path);
        let read1 = |name: &str| -> Result<Vec<f64>, IoError> {
            let ds = file
                .dataset(name)
                .map_err(|_| fmt(format!("not a stresslet run file: no /{name} dataset")))?;
            check_numeric(&ds, len).map_err(|m| fmt(format!("/{name} {m}")))?;
            ds.read_raw().map_err(&e)
        };
        let (x, mut t) = (read1("x")?, read1("t")?);
        let group = file
            .group("fields")
            .map_err(|_| fmt("not a stresslet run file: no /fields group".into()))?;
        let names = group.member_names().map_err(&e)?;
        let (y, z) = (read_axis(&file, "y", path)?, read_axis(&file, "z", path)?);
        for name in &names {
            let shape = group.dataset(name).map_err(&e)?.shape();
            if let Some(snap) = shape.get(1..) {
                check_axes(path, name, snap, &y, &z)?;
            }
        }
        t.truncate(readable_snapshots(&group, &names, t.len()));
        let moving = file.dataset("mesh/x").is_ok();
        Ok(RunFrames {
            y,
            z,
            x,
            t,
            names,
            moving,
            path: path.to_path_buf(),
            file,
        })
    }

    /// What [`read_run`] reads (`snapshots`), or [`read_run_header`] (not), from this open
    /// file: a caller that needs the axes first opens and checks the file once.
    ///
    /// # Errors
    /// As [`read_run`].
    pub fn read(&self, snapshots: bool) -> Result<RunData, IoError> {
        read_opened(&self.file, &self.path, snapshots)
    }

    /// The node positions of snapshot `k` of a run on a moving mesh (`/mesh/x[k]`).
    ///
    /// # Errors
    /// [`IoError::Format`] on a fixed grid's file, or when there is no such snapshot.
    pub fn nodes(&self, k: usize) -> Result<Vec<f64>, IoError> {
        let fmt = format_err(&self.path);
        let ds = self
            .file
            .dataset("mesh/x")
            .map_err(|_| fmt("no /mesh/x dataset: the run is on a fixed grid".into()))?;
        check_numeric(&ds, file_len(&self.path)).map_err(|m| fmt(format!("/mesh/x {m}")))?;
        let shape = ds.shape();
        if shape.len() != 2 || shape[1] != self.x.len() || shape[0] <= k {
            return Err(fmt(format!(
                "/mesh/x has shape {shape:?}, expected (nt > {k}, {})",
                self.x.len()
            )));
        }
        read_frame(&ds, k, &shape[1..]).map_err(h5err(&self.path))
    }

    /// Snapshot `k` of field `name`, flattened row-major (x fastest).
    ///
    /// # Errors
    /// [`IoError::Format`] if there is no such field or snapshot, or its shape does not match
    /// the axes.
    pub fn frame(&self, name: &str, k: usize) -> Result<Vec<f64>, IoError> {
        let fmt = format_err(&self.path);
        let ds = self
            .file
            .dataset(&format!("fields/{name}"))
            .map_err(|_| fmt(format!("no /fields/{name} dataset")))?;
        check_numeric(&ds, file_len(&self.path)).map_err(|m| fmt(format!("/fields/{name} {m}")))?;
        let shape = ds.shape();
        let want: Vec<usize> = [&self.z, &self.y, &self.x]
            .iter()
            .filter(|a| !a.is_empty())
            .map(|a| a.len())
            .collect();
        if shape.len() != want.len() + 1 || shape[1..] != want[..] || shape[0] <= k {
            return Err(fmt(format!(
                "/fields/{name} has shape {shape:?}, expected (nt > {k}, {want:?})"
            )));
        }
        read_frame(&ds, k, &want).map_err(h5err(&self.path))
    }
}

/// How many of the first `nt` snapshots every field of `group` can give. A run killed during
/// an append can leave its newest chunk beyond the end of the file that the last flush
/// recorded (see `read_opened`): one value of the newest snapshot of each field is read to
/// find out, and the count steps back while it does not read.
fn readable_snapshots(group: &hdf5::Group, names: &[String], mut nt: usize) -> usize {
    for name in names {
        let Ok(ds) = group.dataset(name) else {
            continue;
        };
        let shape = ds.shape();
        nt = nt.min(shape.first().copied().unwrap_or(0));
        while nt > 0 && !readable(&ds, nt - 1, &shape[1..]) {
            nt -= 1;
        }
    }
    nt
}

/// Whether the first value of snapshot `k` of a series of snapshots of `shape` reads (the
/// chunk that holds it lies inside the file).
fn readable(ds: &hdf5::Dataset, k: usize, shape: &[usize]) -> bool {
    let mut sel = vec![hdf5::SliceOrIndex::from(k..k + 1)];
    sel.extend(shape.iter().map(|_| hdf5::SliceOrIndex::from(0..1)));
    ds.read_slice::<f64, _, ndarray::IxDyn>(hdf5::Hyperslab::from(sel))
        .is_ok()
}

/// Snapshot `k` of a field's series whose snapshots have `shape`, flattened row-major.
fn read_frame(ds: &hdf5::Dataset, k: usize, shape: &[usize]) -> hdf5::Result<Vec<f64>> {
    let v: ndarray::ArrayD<f64> = ds.read_slice(snapshot_slab(k, shape))?;
    Ok(v.into_iter().collect())
}

/// An optional coordinate axis (`/y`, `/z`), empty where the file has none. One that exists and
/// does not read is corruption, reported as such: read as absent, a box run's file with a
/// damaged `/z` passed for a plane's or a line's.
fn read_axis(file: &hdf5::File, name: &str, path: &Path) -> Result<Vec<f64>, IoError> {
    if !file.link_exists(name) {
        return Ok(vec![]);
    }
    let corrupt = |why: String| IoError::Format {
        path: path.display().to_string(),
        message: format!("corrupt run file: its /{name} axis exists but does not read ({why})"),
    };
    let ds = file
        .dataset(name)
        .map_err(|e| corrupt(crate::hdf5_message(&e)))?;
    check_numeric(&ds, file_len(path)).map_err(corrupt)?;
    let v: Vec<f64> = ds
        .read_raw()
        .map_err(|e| corrupt(crate::hdf5_message(&e)))?;
    if v.is_empty() || v.iter().any(|a| !a.is_finite()) {
        return Err(corrupt("empty, or not finite".into()));
    }
    Ok(v)
}

/// A field's snapshot shape (`[nx]`, `[ny, nx]` or `[nz, ny, nx]`) must be the file's axes:
/// a plane's snapshots need `/y` of length ny and no `/z`, a box's `/y` and `/z`.
fn check_axes(
    path: &Path,
    name: &str,
    snap: &[usize],
    y: &[f64],
    z: &[f64],
) -> Result<(), IoError> {
    let fits = match snap {
        [_] => y.is_empty() && z.is_empty(),
        [ny, _] => y.len() == *ny && z.is_empty(),
        [nz, ny, _] => y.len() == *ny && z.len() == *nz,
        _ => false,
    };
    if fits {
        return Ok(());
    }
    Err(IoError::Format {
        path: path.display().to_string(),
        message: format!(
            "corrupt run file: /fields/{name} has snapshots of shape {snap:?}, but the file's axes are /y of {} and /z of {} points",
            y.len(),
            z.len()
        ),
    })
}

/// Builds an HDF5 file in memory (libhdf5's core driver with no backing store) and returns its
/// bytes: libhdf5 never writes to a disk, so a disk that fills cannot reach it (it crashed in
/// `H5Fflush` on ENOSPC while a small table file was written into the last kilobytes of a
/// disk). The caller writes the bytes with [`crate::files::write_atomic`].
///
/// # Errors
/// [`IoError`] naming `path` (the file the image is for).
pub(crate) fn h5_image(
    path: &Path,
    build: impl FnOnce(&hdf5::File) -> Result<(), IoError>,
) -> Result<Vec<u8>, IoError> {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    // an in-memory file still has a name libhdf5 keys its open files by: one per image
    let name = format!(
        "stresslet-image-{}-{}.h5",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    );
    let e = h5err(path);
    let file = hdf5::File::with_options()
        .with_fapl(|p| p.core_options(1 << 16, false))
        .create(&name)
        .map_err(&e)?;
    build(&file)?;
    file.flush().map_err(&e)?;
    let id = file.id();
    let image = hdf5::sync::sync(|| {
        // SAFETY: `id` is an open file; a null buffer asks for the image's size only, and the
        // second call fills a buffer of exactly that size.
        let len = unsafe { hdf5_sys::h5f::H5Fget_file_image(id, std::ptr::null_mut(), 0) };
        let len = usize::try_from(len).ok()?;
        let mut buf = vec![0u8; len];
        let got = unsafe { hdf5_sys::h5f::H5Fget_file_image(id, buf.as_mut_ptr().cast(), len) };
        (usize::try_from(got).ok() == Some(len)).then_some(buf)
    });
    drop(file);
    image.ok_or_else(|| IoError::Format {
        path: path.display().to_string(),
        message: "libhdf5 did not give the in-memory file's image".into(),
    })
}

/// Writes a small HDF5 file of named 1D and 2D datasets plus scalar attributes on `/`
/// (analysis products: `blowup.h5`, `branch.h5`, `sweep.h5`). The file is built in memory and
/// written all or nothing ([`crate::files::write_atomic`]): on a full disk the call fails with
/// the operating system's reason and `path` keeps what it held.
///
/// # Errors
/// [`IoError`] on any failure.
pub fn write_tables(
    path: &Path,
    attrs: &[(&str, f64)],
    text_attrs: &[(&str, &str)],
    vectors: &[(&str, &[f64])],
    matrices: &[(&str, &[Vec<f64>])],
) -> Result<(), IoError> {
    let image = tables_image(path, attrs, text_attrs, vectors, matrices)?;
    crate::files::write_atomic(path, &image)
}

/// The bytes of the file [`write_tables`] writes, built in memory (to be written with other
/// products all or none, [`crate::files::Staged`]).
///
/// # Errors
/// [`IoError`] naming `path`.
pub fn tables_image(
    path: &Path,
    attrs: &[(&str, f64)],
    text_attrs: &[(&str, &str)],
    vectors: &[(&str, &[f64])],
    matrices: &[(&str, &[Vec<f64>])],
) -> Result<Vec<u8>, IoError> {
    h5_image(path, |file| {
        let e = h5err(path);
        for (name, v) in attrs {
            file.new_attr::<f64>()
                .shape(())
                .create(*name)
                .map_err(&e)?
                .write_scalar(v)
                .map_err(&e)?;
        }
        for (name, v) in text_attrs {
            write_str_attr(file, name, v).map_err(&e)?;
        }
        let names = vectors
            .iter()
            .map(|v| v.0)
            .chain(matrices.iter().map(|m| m.0));
        for name in names {
            if let Some((dir, _)) = name.rsplit_once('/') {
                let mut at = String::new();
                for part in dir.split('/') {
                    at = if at.is_empty() {
                        part.to_string()
                    } else {
                        format!("{at}/{part}")
                    };
                    if file.group(&at).is_err() {
                        file.create_group(&at).map_err(&e)?;
                    }
                }
            }
        }
        for (name, v) in vectors {
            file.new_dataset_builder()
                .with_data(&ArrayView1::from(*v))
                .create(*name)
                .map_err(&e)?;
        }
        for (name, rows) in matrices {
            let nr = rows.len();
            let nc = rows.first().map_or(0, Vec::len);
            let fmt = format_err(path);
            if rows.iter().any(|r| r.len() != nc) {
                return Err(fmt(format!("{name}: rows of unequal length")));
            }
            let flat: Vec<f64> = rows.iter().flatten().copied().collect();
            let view =
                ArrayView2::from_shape((nr, nc), &flat).map_err(|err| fmt(err.to_string()))?;
            file.new_dataset_builder()
                .with_data(&view)
                .create(*name)
                .map_err(&e)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small valid HDF5 file with a group (a symbol table with a local heap).
    fn small_file(path: &Path) {
        let f = hdf5::File::create(path).expect("create");
        let g = f.create_group("fields").expect("group");
        g.new_dataset::<f64>()
            .shape(4)
            .create("phi")
            .expect("dataset")
            .write(&ArrayView1::from(&[1.0, 2.0, 3.0, 4.0][..]))
            .expect("write");
    }

    /// A run killed by SIGKILL during an append can leave a field's newest chunk beyond the
    /// end of allocation that the last flush recorded in the superblock (seen once in CI:
    /// "H5Dread(): addr overflow, addr = 8607144, size = 2048, eoa = 8607144"). The file is
    /// made so on purpose: a finished run's stored end of allocation is moved back to where
    /// its newest snapshot begins. The whole series then does not read; `read_run` keeps every
    /// snapshot before that one, bit for bit.
    #[test]
    fn a_newest_chunk_beyond_the_recorded_end_of_file_loses_that_snapshot_only() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("run.h5");
        let x: Vec<f64> = (0..256).map(|i| f64::from(i) / 256.0).collect();
        let snap = |k: usize| -> Vec<f64> {
            (0..256)
                .map(|i| 1000.0 * (k + 1) as f64 + f64::from(i) * 0.125)
                .collect()
        };
        {
            let mut w =
                RunWriter::create_with(&path, &[&x], &["phi"], &[], "", "test").expect("create");
            for k in 0..3 {
                w.append_snapshot(k as f64, &[snap(k)]).expect("append");
            }
        }
        assert_eq!(read_run(&path).expect("intact").fields[0].1.len(), 3);
        let mut bytes = std::fs::read(&path).expect("read");
        // the newest snapshot's chunk: its values, raw (the chunks are not filtered)
        let head: Vec<u8> = snap(2)[..4].iter().flat_map(|v| v.to_le_bytes()).collect();
        let at = bytes
            .windows(head.len())
            .position(|w| w == head.as_slice())
            .expect("the newest chunk's bytes");
        // superblock version 0: the end-of-file address is the 8 bytes at offset 40
        assert_eq!(bytes[8], 0, "superblock version");
        let eoa = u64::from_le_bytes(bytes[40..48].try_into().expect("8 bytes"));
        assert!((at as u64) < eoa, "the chunk lies inside the recorded file");
        bytes[40..48].copy_from_slice(&(at as u64).to_le_bytes());
        std::fs::write(&path, &bytes).expect("write");
        // the race it stands for: the whole series does not read
        let whole = hdf5::File::open(&path)
            .and_then(|f| f.dataset("fields/phi"))
            .and_then(|d| d.read_raw::<f64>());
        assert!(
            whole.is_err(),
            "the patched file reads whole: the test makes no race"
        );
        let run = read_run(&path).expect("read_run keeps the readable snapshots");
        let phi = run.field("phi").expect("phi");
        assert_eq!(phi.len(), 2);
        for (k, s) in phi.iter().enumerate() {
            assert_eq!(s, &snap(k), "snapshot {k}");
        }
        assert_eq!(run.t, [0.0, 1.0], "/t ends with the readable snapshots");
        // frame by frame (Python's read_frames, `stresslet plot`): the same two snapshots
        let frames = RunFrames::open(&path).expect("open");
        assert_eq!(
            frames.t,
            [0.0, 1.0],
            "RunFrames lists the readable snapshots only"
        );
        let header = read_run_header(&path).expect("header");
        assert_eq!(
            header.t,
            [0.0, 1.0],
            "the header lists the readable snapshots only"
        );
        for k in 0..2 {
            assert_eq!(frames.frame("phi", k).expect("frame"), snap(k), "frame {k}");
        }
    }

    #[test]
    fn a_local_heap_whose_free_list_loops_is_refused_before_libhdf5_reads_it() {
        let dir = tempfile::tempdir().expect("tempdir");
        let good = dir.path().join("good.h5");
        small_file(&good);
        check_local_heaps(&good).expect("a file libhdf5 wrote passes");
        let mut bytes = std::fs::read(&good).expect("read");
        // point a heap's free list at a free block whose "next" is itself
        let mut looped = 0;
        let mut i = 0;
        while let Some(off) = bytes[i..].windows(4).position(|w| w == b"HEAP") {
            let at = i + off;
            i = at + 4;
            let rd = |b: &[u8], k: usize| u64::from_le_bytes(b[k..k + 8].try_into().expect("8"));
            let (size, data) = (rd(&bytes, at + 8), rd(&bytes, at + 24));
            if size < 32 {
                continue;
            }
            let block = 16u64;
            bytes[at + 16..at + 24].copy_from_slice(&block.to_le_bytes());
            let p = usize::try_from(data + block).expect("address");
            bytes[p..p + 8].copy_from_slice(&block.to_le_bytes());
            bytes[p + 8..p + 16].copy_from_slice(&16u64.to_le_bytes());
            looped += 1;
        }
        assert!(looped > 0, "no local heap found");
        let bad = dir.path().join("bad.h5");
        std::fs::write(&bad, &bytes).expect("write");
        let e = check_local_heaps(&bad).expect_err("a looping free list");
        assert!(e.to_string().contains("free list loops"), "{e}");
        // read in blocks of any size, signatures across the blocks' edges included, the scan
        // finds the same
        for block in [1, 5, 64, 1000, 4093] {
            scan_local_heaps(&good, block).expect("the good file passes");
            let e = scan_local_heaps(&bad, block).expect_err("the bad one does not");
            assert!(
                e.to_string().contains("free list loops"),
                "block {block}: {e}"
            );
        }
        // and the readers refuse it with that message instead of reading
        let e = read_snapshot(&bad, -1, &["phi"]).expect_err("refused");
        assert!(e.to_string().contains("corrupt HDF5 local heap"), "{e}");
    }
}
