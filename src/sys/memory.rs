//! How much memory this process may still take, so that a render or a merge whose film
//! cannot fit is refused with an error before it is allocated: an allocation that fails
//! aborts the process, and one the kernel grants but cannot back gets it killed hours
//! later. The machine's free memory is not the whole story: under Slurm, Kubernetes or
//! Docker the process's control group has a limit of its own, and `ulimit -v` limits its
//! address space. The tightest of the three is the one that counts.

use anyhow::{Result, bail};
use std::path::Path;

/// A bound on the memory this process can still take, and where it comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MemoryBound {
    /// Bytes.
    pub bytes: u64,
    /// What sets it, for messages.
    pub source: &'static str,
}

/// Refuses work needing `needed` bytes (`what` says what, for the message) when the
/// tightest bound on this process's memory ([`memory_bound`]) is smaller.
pub fn check_fits(what: &str, needed: u64) -> Result<()> {
    if let Some(bound) = memory_bound()
        && needed > bound.bytes
    {
        let gib = |b: u64| b as f64 / f64::from(1u32 << 30);
        bail!(
            "{what} needs about {:.1} GiB, more than the {:.1} GiB {}",
            gib(needed),
            gib(bound.bytes),
            bound.source
        );
    }
    Ok(())
}

/// The tightest of: the machine's available memory, what the process's control group
/// (v2 or v1, and every group above it) leaves, and what `RLIMIT_AS` leaves of the address
/// space; `None` where none can be read (not Linux).
pub fn memory_bound() -> Option<MemoryBound> {
    let cgroups = std::fs::read_to_string("/proc/self/cgroup").unwrap_or_default();
    [
        available_memory_bytes().map(|bytes| MemoryBound {
            bytes,
            source: "of memory available on this machine",
        }),
        cgroup_room(Path::new("/sys/fs/cgroup"), &cgroups).map(|bytes| MemoryBound {
            bytes,
            source: "left under this process's cgroup memory limit (a batch system's or a \
                     container's)",
        }),
        address_space_room().map(|bytes| MemoryBound {
            bytes,
            source: "left of the address-space limit (ulimit -v)",
        }),
    ]
    .into_iter()
    .flatten()
    .min_by_key(|bound| bound.bytes)
}

/// The memory available to a new process in bytes (`MemAvailable` of `/proc/meminfo`, or
/// `MemTotal` on kernels without it), or `None` where that cannot be read.
pub fn available_memory_bytes() -> Option<u64> {
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok()?;
    field_bytes(&meminfo, "MemAvailable:").or_else(|| field_bytes(&meminfo, "MemTotal:"))
}

/// The `NAME: N kB` line of a `/proc/meminfo` text, in bytes.
fn field_bytes(meminfo: &str, name: &str) -> Option<u64> {
    let line = meminfo.lines().find(|l| l.starts_with(name))?;
    let mut fields = line[name.len()..].split_whitespace();
    let kib: u64 = fields.next()?.parse().ok()?;
    match fields.next() {
        Some("kB") => kib.checked_mul(1024),
        _ => None,
    }
}

/// What the control groups of a process leave it: the smallest (limit − usage) over its
/// group and every group above it, for the cgroup v2 hierarchy and the v1 memory
/// controller mounted under `root`; `cgroups` is the process's `/proc/self/cgroup`. `None`
/// when no group sets a limit.
fn cgroup_room(root: &Path, cgroups: &str) -> Option<u64> {
    let mut room: Option<u64> = None;
    for line in cgroups.lines() {
        // hierarchy-ID:controllers:path
        let mut fields = line.splitn(3, ':');
        let (_, controllers, path) = (fields.next()?, fields.next()?, fields.next()?);
        let (base, limit, usage) = match controllers {
            "" => (root.to_path_buf(), "memory.max", "memory.current"),
            list if list.split(',').any(|c| c == "memory") => (
                root.join("memory"),
                "memory.limit_in_bytes",
                "memory.usage_in_bytes",
            ),
            _ => continue,
        };
        // A container may see its own group as the root of the mount: the path then
        // does not exist below it, and the root's files are the group's.
        let mut group = base.join(path.trim_start_matches('/'));
        if !group.exists() {
            group = base.clone();
        }
        loop {
            if let Some(limit) = read_bytes(&group.join(limit)) {
                let used = read_bytes(&group.join(usage)).unwrap_or(0);
                let left = limit.saturating_sub(used);
                room = Some(room.map_or(left, |r| r.min(left)));
            }
            if group == base || !group.pop() {
                break;
            }
        }
    }
    room
}

/// A cgroup file's byte count; `None` for `max`, an absent file, or v1's "no limit" (a
/// number near 2⁶³, rounded down to a page).
fn read_bytes(path: &Path) -> Option<u64> {
    let text = std::fs::read_to_string(path).ok()?;
    let bytes: u64 = text.trim().parse().ok()?;
    (bytes < 1 << 62).then_some(bytes)
}

/// What `RLIMIT_AS` leaves of the address space beyond the process's current size, or
/// `None` when it is unlimited.
#[cfg(target_os = "linux")]
fn address_space_room() -> Option<u64> {
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: `limit` is a valid rlimit for getrlimit to fill.
    if unsafe { libc::getrlimit(libc::RLIMIT_AS, &mut limit) } != 0
        || limit.rlim_cur == libc::RLIM_INFINITY
    {
        return None;
    }
    // The first field of statm is the address space's size in pages.
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = statm.split_whitespace().next()?.parse().ok()?;
    // SAFETY: sysconf has no preconditions.
    let page = u64::try_from(unsafe { libc::sysconf(libc::_SC_PAGESIZE) }).ok()?;
    Some(limit.rlim_cur.saturating_sub(pages * page))
}

/// Not Linux: no address-space limit is read.
#[cfg(not(target_os = "linux"))]
fn address_space_room() -> Option<u64> {
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_a_field_in_kib() {
        let text = "MemTotal:       24576000 kB\nMemAvailable:   1000 kB\n";
        assert_eq!(field_bytes(text, "MemTotal:"), Some(24_576_000 * 1024));
        assert_eq!(field_bytes(text, "MemAvailable:"), Some(1000 * 1024));
        assert_eq!(field_bytes("MemFree: 5 kB\n", "MemTotal:"), None);
        assert_eq!(field_bytes("MemTotal: many kB\n", "MemTotal:"), None);
        assert_eq!(field_bytes("MemTotal: 5 pages\n", "MemTotal:"), None);
    }

    fn write(path: &Path, text: &str) {
        std::fs::create_dir_all(path.parent().expect("a parent")).expect("creates");
        std::fs::write(path, text).expect("writes");
    }

    #[test]
    fn a_cgroup_v2_limit_leaves_the_least_room_of_the_group_and_those_above() {
        let root = tempfile::tempdir().expect("tempdir");
        let job = root.path().join("slurm/job_7");
        write(&job.join("memory.max"), "4294967296\n");
        write(&job.join("memory.current"), "1073741824\n");
        // The group above leaves less.
        write(&root.path().join("slurm/memory.max"), "3221225472\n");
        write(&root.path().join("slurm/memory.current"), "1073741824\n");
        write(&root.path().join("memory.max"), "max\n");
        assert_eq!(cgroup_room(root.path(), "0::/slurm/job_7\n"), Some(2 << 30));
        // Without limits, no bound.
        write(&job.join("memory.max"), "max\n");
        write(&root.path().join("slurm/memory.max"), "max\n");
        assert_eq!(cgroup_room(root.path(), "0::/slurm/job_7\n"), None);
    }

    #[test]
    fn a_cgroup_v1_memory_limit_is_read_and_its_no_limit_value_is_not() {
        let root = tempfile::tempdir().expect("tempdir");
        let group = root.path().join("memory/docker/abc");
        write(&group.join("memory.limit_in_bytes"), "2147483648\n");
        write(&group.join("memory.usage_in_bytes"), "536870912\n");
        write(
            &root.path().join("memory/memory.limit_in_bytes"),
            "9223372036854771712\n",
        );
        let cgroups = "12:pids:/docker/abc\n4:memory:/docker/abc\n1:cpu,cpuacct:/docker/abc\n";
        assert_eq!(cgroup_room(root.path(), cgroups), Some(1536 << 20));
    }

    #[test]
    fn a_container_that_sees_its_group_as_the_root_reads_the_root() {
        let root = tempfile::tempdir().expect("tempdir");
        write(&root.path().join("memory.max"), "1073741824\n");
        write(&root.path().join("memory.current"), "0\n");
        assert_eq!(
            cgroup_room(root.path(), "0::/kubepods/pod1/c2\n"),
            Some(1 << 30)
        );
    }
}
