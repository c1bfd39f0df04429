//! How much memory a bake may take: the least of what the machine has
//! available, what the process's own limits leave, and an explicit cap
//! (MATH.md §4.5, "Memory").
//!
//! A bake's peak resident memory is [`BakeOptions::memory_estimate`]
//! (measured: 383 MiB resident against an estimate of 375 MiB for a 2048²
//! map at K = 16, `/usr/bin/time -v fiberlod bake`), and its peak address
//! space is about 1.5 times that (589 MiB of `VmPeak` for the same bake,
//! 170 MiB for a 1024² one against 94 MiB, less a baseline of about 30
//! MiB): large zeroed buffers are mapped before they are touched.
//! [`ADDRESS_SPACE_FACTOR`] holds that ratio.
//!
//! What it cannot do: see memory another process will take meanwhile, or
//! limits other than Linux's `/proc/meminfo`, cgroup v2 `memory.max` and
//! `RLIMIT_AS`/`RLIMIT_DATA` (elsewhere only the explicit cap applies).

use super::BakeOptions;
use crate::fs::describe_bytes as amount;

/// Peak address space over peak resident memory of a bake (measured; see
/// the module).
pub const ADDRESS_SPACE_FACTOR: f64 = 1.5;

/// What may limit a bake, with the bytes it leaves.
#[derive(Clone, Debug, PartialEq)]
pub struct Limit {
    /// Bytes the bake may use.
    pub bytes: u64,
    /// Whether the limit is on address space (a process limit) rather than
    /// resident memory.
    pub address_space: bool,
    /// What sets it, in words for the error message.
    pub why: String,
}

/// The limits that apply now, in no order. Empty where nothing is known.
pub fn limits() -> Vec<Limit> {
    let mut out = Vec::new();
    if let Some(bytes) = env_cap() {
        out.push(Limit { bytes, address_space: false, why: "FIBERLOD_BAKE_MEMORY_GIB allows".into() });
    }
    #[cfg(target_os = "linux")]
    {
        let gib = amount;
        if let Some(avail) = meminfo("MemAvailable:") {
            out.push(Limit { bytes: avail, address_space: false, why: "of memory the system has available".into() });
        }
        let cg = |f: &str| std::fs::read_to_string(format!("/sys/fs/cgroup/{f}")).ok();
        if let (Some(max), Some(cur)) = (cg("memory.max"), cg("memory.current")) {
            if let (Ok(max), Ok(cur)) = (max.trim().parse::<u64>(), cur.trim().parse::<u64>()) {
                out.push(Limit {
                    bytes: max.saturating_sub(cur),
                    address_space: false,
                    why: format!("its container's memory limit leaves (memory.max {}, {} in use)", gib(max), gib(cur)),
                });
            }
        }
        for (resource, name, field) in [
            (libc::RLIMIT_AS, "address-space limit (ulimit -v)", "VmSize:"),
            (libc::RLIMIT_DATA, "data limit (ulimit -d)", "VmData:"),
        ] {
            let mut r = libc::rlimit { rlim_cur: 0, rlim_max: 0 };
            // SAFETY: `r` is a valid rlimit for getrlimit to fill.
            if unsafe { libc::getrlimit(resource, &mut r) } != 0 || r.rlim_cur == libc::RLIM_INFINITY {
                continue;
            }
            let used = status(field).unwrap_or(0);
            // rlim_t is u64 on 64-bit Linux, a C long on some 32-bit targets.
            #[allow(clippy::useless_conversion)]
            let cap = u64::from(r.rlim_cur);
            out.push(Limit {
                bytes: cap.saturating_sub(used),
                address_space: true,
                why: format!("this process's {name} leaves ({} with {} in use)", gib(cap), gib(used)),
            });
        }
    }
    out
}

/// `FIBERLOD_BAKE_MEMORY_GIB` in bytes, when it holds a positive number.
fn env_cap() -> Option<u64> {
    std::env::var("FIBERLOD_BAKE_MEMORY_GIB")
        .ok()
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|g| g.is_finite() && *g > 0.0)
        .map(|g| (g * (1u64 << 30) as f64) as u64)
}

/// A `kB` field of `/proc/meminfo`, in bytes.
#[cfg(target_os = "linux")]
fn meminfo(field: &str) -> Option<u64> {
    kb_field(&std::fs::read_to_string("/proc/meminfo").ok()?, field)
}

/// A `kB` field of `/proc/self/status`, in bytes.
#[cfg(target_os = "linux")]
fn status(field: &str) -> Option<u64> {
    kb_field(&std::fs::read_to_string("/proc/self/status").ok()?, field)
}

#[cfg(target_os = "linux")]
fn kb_field(text: &str, field: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with(field))?;
    let kb: u64 = line[field.len()..].split_whitespace().next()?.parse().ok()?;
    Some(kb * 1024)
}

/// Refuses a bake of a `size`² map with `options` that does not fit
/// `limits`, saying what it needs and what limits it.
pub fn check(options: &BakeOptions, size: u32, colour: bool, limits: &[Limit]) -> Result<(), String> {
    let what = format!("baking a {size}×{size} map at K = {}", options.k);
    let need = options.memory_estimate(size) + if colour { options.colour_estimate(size) } else { 0 };
    check_need(&what, need, limits).map_err(|e| format!("{e}: bake a smaller map or fewer clusters{}", raise_hint(&e)))
}

/// Refuses work (`what`: "baking a …", "decoding a …") whose peak resident
/// memory is `need` bytes (and its address space [`ADDRESS_SPACE_FACTOR`]
/// times that) when it does not fit `limits`.
pub fn check_need(what: &str, need: u64, limits: &[Limit]) -> Result<(), String> {
    let need_as = (need as f64 * ADDRESS_SPACE_FACTOR) as u64;
    for l in limits {
        let wants = if l.address_space { need_as } else { need };
        if wants > l.bytes {
            return Err(format!(
                "{what} needs about {} of memory ({} of address space), more than the {} {}",
                amount(need),
                amount(need_as),
                amount(l.bytes),
                l.why
            ));
        }
    }
    Ok(())
}

/// The advice to raise the explicit cap, where that is what refused.
fn raise_hint(e: &str) -> &'static str {
    if e.contains("FIBERLOD_BAKE_MEMORY_GIB") {
        ", or raise FIBERLOD_BAKE_MEMORY_GIB"
    } else {
        ""
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first limit the bake does not fit names itself and the need;
    /// an address-space limit is held to 1.5 times the resident need.
    #[test]
    fn a_bake_is_held_to_every_limit() {
        let o = BakeOptions { k: 16, ..BakeOptions::default() };
        let need = o.memory_estimate(1024);
        let resident = |bytes| Limit { bytes, address_space: false, why: "of memory available".into() };
        let space = |bytes| Limit { bytes, address_space: true, why: "the limit leaves".into() };
        assert!(check(&o, 1024, false, &[resident(need), space(need * 3 / 2 + 1)]).is_ok());
        let e = check(&o, 1024, false, &[resident(need - 1)]).unwrap_err();
        assert!(
            e.starts_with("baking a 1024×1024 map at K = 16 needs about 94 MiB of memory (140 MiB of address space)")
                && e.contains("of memory available"),
            "{e}"
        );
        let e = check(&o, 1024, false, &[resident(need), space(need)]).unwrap_err();
        assert!(e.contains("the limit leaves"), "{e}");
    }

    /// On Linux the machine's available memory is always among the limits.
    #[cfg(target_os = "linux")]
    #[test]
    fn linux_limits_include_available_memory() {
        let l = limits();
        assert!(l.iter().any(|l| l.why.contains("available") && l.bytes > 0), "{l:?}");
    }
}
