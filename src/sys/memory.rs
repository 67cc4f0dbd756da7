//! How much memory the machine has free, so that a render whose film cannot fit is refused
//! with an error before it is allocated (an allocation that fails aborts the process, and
//! one that the kernel grants but cannot back gets it killed hours later).

/// The memory available to a new process in bytes (`MemAvailable` of `/proc/meminfo`, or
/// `MemTotal` on kernels without it), or `None` where that cannot be read (not Linux).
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
}
