//! The C ABI of the `FosmcStcController` FMU; the law is in the `fosmc-controller` crate.
fmi2_framework::export_fmi2!(fosmc_controller::FosmcStcController);
