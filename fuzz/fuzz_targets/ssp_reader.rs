#![no_main]
//! The masters' reader of untrusted SSP archives: any bytes as an archive (entry checks, the SSD read up to
//! its limit) and any text as an SSD. A panic, a hang or more memory than the limit is a finding.
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let limits = cosim_master::archive::Limits::DEFAULT;
    if let Ok(mut zip) = cosim_master::archive::open(std::io::Cursor::new(data), "fuzzed", &limits)
        && let Ok(ssd) =
            cosim_master::archive::read_entry(&mut zip, "SystemStructure.ssd", limits.max_xml_bytes, "fuzzed")
    {
        let _ = cosim_master::ssp::parse_ssd(&String::from_utf8_lossy(&ssd));
    }
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = cosim_master::ssp::parse_ssd(text);
    }
});
