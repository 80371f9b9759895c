use crate::types::{fmi2CallbackLogger, fmi2ComponentEnvironment, fmi2Status};
use fmi3_types::{fmi3LogMessageCallback, fmi3Status};
use model_description::LogCategory;
use std::ffi::CString;

/// Where messages go: the callback of the FMI version the instance was made through.
#[derive(Clone, Copy)]
pub enum Sink {
    Fmi2(fmi2CallbackLogger),
    Fmi3(fmi3LogMessageCallback),
}

/// The master's logger callback with the instance's category switches.
pub struct Logger {
    sink: Sink,
    environment: fmi2ComponentEnvironment,
    instance_name: CString,
    /// Each debug category and whether it is on; errors and warnings always reach the master.
    categories: Vec<(&'static str, bool)>,
    /// Whether `logAll` is on, asked before every call: kept apart from the list.
    trace: bool,
}

pub const CATEGORY_ERROR: &str = "logStatusError";
pub const CATEGORY_WARNING: &str = "logStatusWarning";
pub const CATEGORY_EVENTS: &str = "logEvents";
pub const CATEGORY_ALL: &str = "logAll";

/// Turns text that may hold NUL bytes into a C string, with each NUL shown as `\0`.
pub fn c_text(text: &str) -> CString {
    CString::new(text.replace('\0', "\\0")).expect("NUL bytes were replaced")
}

impl Logger {
    pub fn new(
        callback: fmi2CallbackLogger,
        environment: fmi2ComponentEnvironment,
        instance_name: &str,
        logging_on: bool,
        categories: &[LogCategory],
    ) -> Self {
        Self::to_sink(Sink::Fmi2(callback), environment, instance_name, logging_on, categories)
    }

    pub fn to_sink(
        sink: Sink,
        environment: fmi2ComponentEnvironment,
        instance_name: &str,
        logging_on: bool,
        categories: &[LogCategory],
    ) -> Self {
        let mut logger = Logger {
            sink,
            environment,
            instance_name: c_text(instance_name),
            categories: categories.iter().map(|c| (c.name, logging_on)).collect(),
            trace: false,
        };
        logger.trace = logger.enabled(CATEGORY_ALL);
        logger
    }

    /// Applies `fmi2SetDebugLogging`. With no category named, every category takes `on`. Switching on a
    /// list logs exactly the listed categories (the others go off), so that a list narrows what is
    /// logged; switching off a list turns those off and leaves the others. An unknown category changes
    /// nothing and is reported.
    pub fn set_debug_logging(&mut self, on: bool, names: &[String]) -> Result<(), String> {
        if let Some(unknown) = names.iter().find(|n| !self.categories.iter().any(|(c, _)| c == n)) {
            let known: Vec<&str> = self.categories.iter().map(|(c, _)| *c).collect();
            return Err(format!("unknown log category '{unknown}' (declared: {})", known.join(", ")));
        }
        for (name, enabled) in &mut self.categories {
            let listed = names.iter().any(|n| n == name);
            if names.is_empty() || listed {
                *enabled = on;
            } else if on {
                *enabled = false;
            }
        }
        self.trace = self.enabled(CATEGORY_ALL);
        Ok(())
    }

    fn enabled(&self, category: &str) -> bool {
        self.categories.iter().any(|&(c, on)| c == category && on)
    }

    /// Errors and warnings always reach the master; the other categories only when switched on.
    pub fn log(&self, status: fmi2Status, category: &'static str, message: &str) {
        let always = matches!(category, CATEGORY_ERROR | CATEGORY_WARNING);
        if !always && !self.enabled(category) {
            return;
        }
        let category = c_text(category);
        let message = c_text(message);
        match self.sink {
            // The message is the argument of a "%s" format: a '%' in it is never read as a directive.
            Sink::Fmi2(Some(callback)) => unsafe {
                callback(
                    self.environment,
                    self.instance_name.as_ptr(),
                    status,
                    category.as_ptr(),
                    c"%s".as_ptr(),
                    message.as_ptr(),
                );
            },
            // FMI 3 passes the message as it is: no format.
            Sink::Fmi3(Some(callback)) => unsafe {
                callback(self.environment, fmi3_status(status), category.as_ptr(), message.as_ptr());
            },
            Sink::Fmi2(None) | Sink::Fmi3(None) => {}
        }
    }

    pub fn error(&self, message: &str) {
        self.log(fmi2Status::Error, CATEGORY_ERROR, message);
    }

    pub fn event(&self, message: &str) {
        self.log(fmi2Status::OK, CATEGORY_EVENTS, message);
    }

    pub fn trace(&self, message: &str) {
        self.log(fmi2Status::OK, CATEGORY_ALL, message);
    }

    pub fn wants_trace(&self) -> bool {
        self.trace
    }
}

/// The FMI 3 status of the same meaning (the codes agree; fmi2Pending has none and never occurs here).
pub fn fmi3_status(status: fmi2Status) -> fmi3Status {
    match status {
        fmi2Status::OK => fmi3Status::OK,
        fmi2Status::Warning => fmi3Status::Warning,
        fmi2Status::Discard => fmi3Status::Discard,
        fmi2Status::Error | fmi2Status::Pending => fmi3Status::Error,
        fmi2Status::Fatal => fmi3Status::Fatal,
    }
}

/// The log categories of every FMU of this framework; `fmi2SetDebugLogging` accepts only these.
pub fn categories() -> Vec<LogCategory> {
    vec![
        LogCategory { name: "logStatusError", description: "Calls that return fmi2Error or fmi2Fatal" },
        LogCategory { name: "logStatusWarning", description: "Calls that return fmi2Warning" },
        LogCategory { name: "logEvents", description: "Informational messages: design choices, state changes" },
        LogCategory { name: "logAll", description: "Every call into the FMU" },
    ]
}
