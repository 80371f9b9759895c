#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| gyroscope_fuzz::fuzz_state::<fmu_plant::GyroscopePlant>(data, 1e-3));
