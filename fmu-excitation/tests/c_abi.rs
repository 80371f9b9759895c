//! The built `GyroscopeExcitation` binary driven through its C ABI: the framework's rules.

mod common;
use common::subject;

fmi2_conformance::conformance_tests!(subject, steps = 200);
fmi2_conformance::conformance_tests_fmi3!(subject, steps = 200);
