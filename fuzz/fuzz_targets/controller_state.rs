#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| gyroscope_fuzz::fuzz_state::<fmu_controller::FosmcStcController>(data, 1e-4));
