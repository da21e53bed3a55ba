//! How much memory this process can still allocate. The machine's `MemAvailable` is only one
//! limit: a Slurm job or a container gets a cgroup limit, and `ulimit -v` sets an address-space
//! limit (RLIMIT_AS). A size check against `MemAvailable` alone passed a 128³ box under
//! `ulimit -v 2000000`, which then aborted in its first allocation.

use std::path::{Path, PathBuf};

/// The limits that apply to this process, in bytes (`None`: that limit is not set or not
/// readable here).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MemoryLimits {
    /// `MemAvailable` of /proc/meminfo.
    pub machine: Option<f64>,
    /// The address-space limit (RLIMIT_AS) less the address space already in use (`VmSize`).
    pub address_space: Option<f64>,
    /// The tightest cgroup limit on this process's cgroup and its ancestors, less its usage.
    pub cgroup: Option<f64>,
}

impl MemoryLimits {
    /// Reads the limits of this process now.
    pub fn now() -> Self {
        MemoryLimits {
            machine: machine_available(),
            address_space: address_space_room(),
            cgroup: std::fs::read_to_string("/proc/self/cgroup")
                .ok()
                .and_then(|text| cgroup_room(Path::new("/sys/fs/cgroup"), &text)),
        }
    }

    /// The least of the limits that are known.
    pub fn available(&self) -> Option<f64> {
        [self.machine, self.address_space, self.cgroup]
            .into_iter()
            .flatten()
            .reduce(f64::min)
    }

    /// Which limit binds, in words (`the address-space limit (ulimit -v)`).
    pub fn binding(&self) -> &'static str {
        let a = self.available();
        if a.is_some() && a == self.address_space {
            "the address-space limit (ulimit -v) leaves"
        } else if a.is_some() && a == self.cgroup {
            "the cgroup memory limit (a job's or a container's) leaves"
        } else {
            "this machine has"
        }
    }
}

/// The memory this process can still allocate (the least of [`MemoryLimits`]), if known.
pub fn available_memory() -> Option<f64> {
    MemoryLimits::now().available()
}

fn machine_available() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    kib_line(&text, "MemAvailable:")
}

/// A `Name:   1234 kB` line of /proc, in bytes.
fn kib_line(text: &str, name: &str) -> Option<f64> {
    let line = text.lines().find(|l| l.starts_with(name))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

fn address_space_room() -> Option<f64> {
    let mut lim = std::mem::MaybeUninit::<libc::rlimit>::zeroed();
    // SAFETY: a valid resource and a writable rlimit buffer.
    if unsafe { libc::getrlimit(libc::RLIMIT_AS, lim.as_mut_ptr()) } != 0 {
        return None;
    }
    // SAFETY: getrlimit returned 0, so it filled the buffer.
    let lim = unsafe { lim.assume_init() };
    if lim.rlim_cur == libc::RLIM_INFINITY {
        return None;
    }
    let used = std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|t| kib_line(&t, "VmSize:"))
        .unwrap_or(0.0);
    Some((lim.rlim_cur as f64 - used).max(0.0))
}

/// The room under the cgroup limits of the process whose `/proc/self/cgroup` reads
/// `proc_cgroup`, with the cgroup file systems mounted at `root` (`/sys/fs/cgroup`): cgroup v2
/// (`0::/path`: `memory.max` less `memory.current`) or v1 (`N:memory:/path`:
/// `memory.limit_in_bytes` less `memory.usage_in_bytes`, under `root/memory`). Every ancestor's
/// limit binds too, so the least room on the way up to the root is taken. `None` where no
/// limit is set (`max`, or v1's "unlimited" 2^63 − 4096 rounded to a page).
pub fn cgroup_room(root: &Path, proc_cgroup: &str) -> Option<f64> {
    let mut best: Option<f64> = None;
    for line in proc_cgroup.lines() {
        let mut parts = line.splitn(3, ':');
        let (_, controllers, path) = (parts.next()?, parts.next()?, parts.next()?);
        let (base, limit, usage) = if controllers.is_empty() {
            (root.to_path_buf(), "memory.max", "memory.current")
        } else if controllers.split(',').any(|c| c == "memory") {
            (
                root.join("memory"),
                "memory.limit_in_bytes",
                "memory.usage_in_bytes",
            )
        } else {
            continue;
        };
        let mut dir: PathBuf = base.join(path.trim_start_matches('/'));
        loop {
            if let Some(room) = room_in(&dir, limit, usage) {
                best = Some(best.map_or(room, |b: f64| b.min(room)));
            }
            if dir == base || !dir.pop() || !dir.starts_with(&base) {
                break;
            }
        }
    }
    best
}

/// `limit − usage` in the cgroup directory `dir`, if it sets a limit.
fn room_in(dir: &Path, limit: &str, usage: &str) -> Option<f64> {
    let text = std::fs::read_to_string(dir.join(limit)).ok()?;
    let cap: f64 = text.trim().parse().ok()?;
    // v1 writes "no limit" as the largest page-aligned i64
    if !cap.is_finite() || cap >= 9.0e18 {
        return None;
    }
    let used = std::fs::read_to_string(dir.join(usage))
        .ok()
        .and_then(|t| t.trim().parse::<f64>().ok())
        .unwrap_or(0.0);
    Some((cap - used).max(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn put(root: &Path, rel: &str, text: &str) {
        let p = root.join(rel);
        std::fs::create_dir_all(p.parent().expect("parent")).expect("mkdir");
        std::fs::write(p, text).expect("write");
    }

    #[test]
    fn cgroup_v2_takes_the_tightest_limit_on_the_way_to_the_root() {
        let d = tempfile::tempdir().expect("tempdir");
        let root = d.path();
        // a job's cgroup without a limit, inside a slice limited to 4 GiB of which 1 GiB is used
        put(root, "slurm/job_7/memory.max", "max\n");
        put(root, "slurm/job_7/memory.current", "1000\n");
        put(root, "slurm/memory.max", "4294967296\n");
        put(root, "slurm/memory.current", "1073741824\n");
        let room = cgroup_room(root, "0::/slurm/job_7\n").expect("a limit");
        assert_eq!(room, 3.0 * 1073741824.0);
        // the job's own limit binds when it is tighter
        put(root, "slurm/job_7/memory.max", "2147483648\n");
        let room = cgroup_room(root, "0::/slurm/job_7\n").expect("a limit");
        assert_eq!(room, 2147483648.0 - 1000.0);
        // no limit anywhere
        put(root, "slurm/job_7/memory.max", "max\n");
        put(root, "slurm/memory.max", "max\n");
        assert_eq!(cgroup_room(root, "0::/slurm/job_7\n"), None);
    }

    #[test]
    fn cgroup_v1_reads_the_memory_controller_and_ignores_unlimited() {
        let d = tempfile::tempdir().expect("tempdir");
        let root = d.path();
        let text = "12:cpu,cpuacct:/docker/abc\n4:memory:/docker/abc\n1:name=systemd:/docker/abc\n";
        put(
            root,
            "memory/docker/abc/memory.limit_in_bytes",
            "536870912\n",
        );
        put(
            root,
            "memory/docker/abc/memory.usage_in_bytes",
            "36870912\n",
        );
        put(
            root,
            "memory/memory.limit_in_bytes",
            "9223372036854771712\n",
        );
        assert_eq!(cgroup_room(root, text), Some(500_000_000.0));
        // a usage above the limit leaves no room, not a negative one
        put(
            root,
            "memory/docker/abc/memory.usage_in_bytes",
            "936870912\n",
        );
        assert_eq!(cgroup_room(root, text), Some(0.0));
        // no memory controller line: no limit known
        assert_eq!(cgroup_room(root, "12:cpu:/x\n"), None);
    }

    #[test]
    fn the_least_known_limit_binds_and_is_named() {
        let l = MemoryLimits {
            machine: Some(8e9),
            address_space: Some(2e9),
            cgroup: None,
        };
        assert_eq!(l.available(), Some(2e9));
        assert!(l.binding().contains("ulimit -v"));
        let l = MemoryLimits {
            machine: Some(8e9),
            address_space: None,
            cgroup: Some(3e9),
        };
        assert!(l.binding().contains("cgroup"));
        assert_eq!(MemoryLimits::default().available(), None);
    }
}
