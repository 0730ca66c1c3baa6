//! The instance's logger: categories switched by fmi2SetDebugLogging, and a
//! queue for messages raised on a worker thread (the importer's logger is
//! only ever called from the importer's own thread). Generic: it knows
//! the FMI status kinds and categories, nothing of the model.

use super::xml::LOG_CATEGORIES;
use std::sync::Mutex;

/// fmi2Status values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
#[repr(i32)]
pub enum Status {
    Ok = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
}

/// Where log messages go; the C layer supplies one that calls the
/// environment's logger with (status, category, message).
pub type LogSink = Box<dyn Fn(Status, &str, &str) + Send>;

/// A message held back: (status, category, text).
type Queued = (Status, &'static str, String);

pub struct Log {
    sink: LogSink,
    on: bool,
    /// Empty: every category.
    categories: Vec<String>,
    /// While `Some`, messages queue here instead of reaching the sink.
    deferred: Option<Mutex<Vec<Queued>>>,
}

fn category_for(status: Status) -> &'static str {
    match status {
        Status::Ok | Status::Discard => "logEvents",
        Status::Warning => "logStatusWarning",
        Status::Error => "logStatusError",
        Status::Fatal => "logStatusFatal",
    }
}

impl Log {
    pub fn new(on: bool, sink: LogSink) -> Log {
        Log { sink, on, categories: Vec::new(), deferred: None }
    }

    fn enabled(&self, category: &str) -> bool {
        self.on && (self.categories.is_empty() || self.categories.iter().any(|c| c == category))
    }

    /// Errors and fatal errors always reach the importer; the rest as
    /// fmi2SetDebugLogging chose.
    pub fn log(&self, status: Status, msg: &str) {
        let cat = category_for(status);
        if status >= Status::Error || self.enabled(cat) {
            match &self.deferred {
                Some(q) => q.lock().unwrap_or_else(|e| e.into_inner()).push((status, cat, msg.to_string())),
                None => (self.sink)(status, cat, msg),
            }
        }
    }

    /// Logs `msg` as an error and returns fmi2Error.
    pub fn error(&self, msg: &str) -> Status {
        self.log(Status::Error, msg);
        Status::Error
    }

    /// True when `logCalls` messages are delivered (so callers format them only then).
    pub fn logs_calls(&self) -> bool {
        self.enabled("logCalls")
    }

    pub fn log_call(&self, msg: &str) {
        if self.logs_calls() {
            (self.sink)(Status::Ok, "logCalls", msg);
        }
    }

    pub fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Result<(), String> {
        if let Some(c) = categories.iter().find(|c| !LOG_CATEGORIES.iter().any(|(n, _)| n == c)) {
            return Err(format!("unknown log category {c:?}"));
        }
        self.on = on;
        self.categories = categories.to_vec();
        Ok(())
    }

    /// Queue messages (on) or stop queueing (off, dropping none: call
    /// [`Log::flush`] first).
    pub fn defer(&mut self, on: bool) {
        self.deferred = if on { Some(Mutex::new(Vec::new())) } else { None };
    }

    /// Emits the queued messages on the calling thread.
    pub fn flush(&mut self) {
        if let Some(q) = self.deferred.take() {
            for (status, cat, msg) in q.into_inner().unwrap_or_else(|e| e.into_inner()) {
                (self.sink)(status, cat, &msg);
            }
        }
    }
}
