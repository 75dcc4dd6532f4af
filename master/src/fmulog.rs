//! The FMU's logger callback reaches us through the `log` facade (the importer's C shim formats
//! the message and logs it with the instance name as target and module path "logger"). We keep
//! the last messages of each instance so that an error can quote them, echo warnings and errors
//! to stderr, and echo everything with `--log-fmi-calls`.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

static ECHO_ALL: AtomicBool = AtomicBool::new(false);
static KEPT: Mutex<VecDeque<(String, String)>> = Mutex::new(VecDeque::new());
const KEEP: usize = 256;

struct Capture;

impl log::Log for Capture {
    fn enabled(&self, _: &log::Metadata) -> bool {
        true
    }
    fn log(&self, record: &log::Record) {
        if record.module_path() != Some("logger") {
            return;
        }
        let line = format!("{}: {}", record.level(), record.args());
        if ECHO_ALL.load(Ordering::Relaxed) || record.level() <= log::Level::Warn {
            eprintln!("[{}] {line}", record.target());
        }
        let mut kept = KEPT.lock().unwrap_or_else(|p| p.into_inner());
        if kept.len() >= KEEP {
            kept.pop_front();
        }
        kept.push_back((record.target().to_string(), line));
    }
    fn flush(&self) {}
}

/// Installs the capture (once per process; a host that installed its own logger keeps it).
pub fn install(echo_all: bool) {
    static CAPTURE: Capture = Capture;
    if log::set_logger(&CAPTURE).is_ok() {
        log::set_max_level(log::LevelFilter::Trace);
    }
    if echo_all {
        ECHO_ALL.store(true, Ordering::Relaxed);
    }
}

/// Takes the kept messages of one instance.
pub fn take(instance: &str) -> Vec<String> {
    let mut kept = KEPT.lock().unwrap_or_else(|p| p.into_inner());
    let mut out = Vec::new();
    kept.retain(|(who, line)| {
        if who == instance {
            out.push(line.clone());
            false
        } else {
            true
        }
    });
    out
}
