//! What the report says about the machine it was measured on.

use serde::Serialize;

/// The machine, and how busy it was.
#[derive(Debug, Clone, Serialize)]
pub(super) struct Machine {
    pub(super) cpu_model: String,
    pub(super) cores: usize,
    pub(super) load_start: Option<f64>,
    pub(super) load_end: Option<f64>,
    pub(super) rustc: String,
    /// The profile our side was built with (`cargo xtask` is the dev profile).
    pub(super) profile: &'static str,
}

impl Machine {
    /// Reads everything but the final load average (see [`Machine::finish`]).
    pub(super) fn now() -> Self {
        let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
        Machine {
            cpu_model: cpu_model(&cpuinfo).unwrap_or_else(|| "unknown CPU".to_owned()),
            cores: std::thread::available_parallelism().map_or(0, |n| n.get()),
            load_start: super::load_average(),
            load_end: None,
            rustc: rustc_version(),
            profile: if cfg!(debug_assertions) {
                "dev (opt-level 2, debug assertions)"
            } else {
                "release"
            },
        }
    }

    /// Records the load average at the end of the run.
    pub(super) fn finish(&mut self) {
        self.load_end = super::load_average();
    }
}

/// The first `model name` of a `/proc/cpuinfo` text.
pub(super) fn cpu_model(cpuinfo: &str) -> Option<String> {
    cpuinfo.lines().find_map(|line| {
        let (key, value) = line.split_once(':')?;
        (key.trim() == "model name").then(|| value.trim().to_owned())
    })
}

fn rustc_version() -> String {
    let rustc = std::env::var_os("RUSTC").unwrap_or_else(|| "rustc".into());
    std::process::Command::new(rustc)
        .arg("--version")
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map_or_else(|| "rustc ?".to_owned(), |s| s.trim().to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_model_from_cpuinfo() {
        let text = "processor\t: 0\nvendor_id\t: AuthenticAMD\nmodel name\t: AMD EPYC 7B13\n\
                    processor\t: 1\nmodel name\t: AMD EPYC 7B13\n";
        assert_eq!(cpu_model(text).as_deref(), Some("AMD EPYC 7B13"));
        assert_eq!(cpu_model("processor: 0\n"), None);
    }
}
