//! The C ABI of the `GyroscopePlant` FMU; the model is in the `gyroscope-plant` crate.
fmi2_framework::export_fmi2!(gyroscope_plant::GyroscopePlant);
