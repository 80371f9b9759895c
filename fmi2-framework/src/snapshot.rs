//! The serialized FMU state: a self-describing, versioned little-endian format, never a memory dump.
//!
//! ```text
//! magic        8 bytes  "FMI2STAT"
//! version      u16      FORMAT_VERSION
//! identifier   u32 length + UTF-8   model identifier
//! guid         u32 length + UTF-8   GUID of the model description
//! payload      u64 length + bytes   framework state, values, model state
//! checksum     u32      CRC-32 of every byte before it
//! ```

pub const MAGIC: &[u8; 8] = b"FMI2STAT";
pub const FORMAT_VERSION: u16 = 1;

#[derive(Default)]
pub struct StateWriter {
    bytes: Vec<u8>,
}

impl StateWriter {
    pub fn new() -> Self {
        StateWriter::default()
    }

    pub fn f64(&mut self, x: f64) {
        self.bytes.extend_from_slice(&x.to_le_bytes());
    }

    pub fn u64(&mut self, x: u64) {
        self.bytes.extend_from_slice(&x.to_le_bytes());
    }

    pub fn i32(&mut self, x: i32) {
        self.bytes.extend_from_slice(&x.to_le_bytes());
    }

    pub fn u32(&mut self, x: u32) {
        self.bytes.extend_from_slice(&x.to_le_bytes());
    }

    pub fn u8(&mut self, x: u8) {
        self.bytes.push(x);
    }

    pub fn bool(&mut self, b: bool) {
        self.bytes.push(b as u8);
    }

    /// A length-prefixed byte string.
    pub fn bytes(&mut self, b: &[u8]) {
        self.u64(b.len() as u64);
        self.bytes.extend_from_slice(b);
    }

    pub fn f64s(&mut self, xs: &[f64]) {
        self.u64(xs.len() as u64);
        for &x in xs {
            self.f64(x);
        }
    }

    pub fn into_bytes(self) -> Vec<u8> {
        self.bytes
    }
}

/// Reads what `StateWriter` wrote; every read checks that the bytes are there.
pub struct StateReader<'a> {
    bytes: &'a [u8],
    position: usize,
}

impl<'a> StateReader<'a> {
    pub fn new(bytes: &'a [u8]) -> Self {
        StateReader { bytes, position: 0 }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self.position.checked_add(n).filter(|&e| e <= self.bytes.len());
        match end {
            Some(end) => {
                let slice = &self.bytes[self.position..end];
                self.position = end;
                Ok(slice)
            }
            None => Err(format!(
                "state data ends early: {n} bytes wanted at offset {} of {}",
                self.position,
                self.bytes.len()
            )),
        }
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], String> {
        Ok(self.take(N)?.try_into().expect("take returns N bytes"))
    }

    pub fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_le_bytes(self.array()?))
    }

    pub fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.array()?))
    }

    pub fn i32(&mut self) -> Result<i32, String> {
        Ok(i32::from_le_bytes(self.array()?))
    }

    pub fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.array()?))
    }

    pub fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }

    pub fn bool(&mut self) -> Result<bool, String> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            other => Err(format!("boolean byte {other} is neither 0 nor 1")),
        }
    }

    /// A length that must fit in what is left, `item_size` bytes an item.
    pub fn length(&mut self, item_size: usize) -> Result<usize, String> {
        let n = self.u64()?;
        let left = (self.bytes.len() - self.position) as u64;
        if n.checked_mul(item_size as u64).is_none_or(|total| total > left) {
            return Err(format!("length {n} exceeds the {left} bytes left"));
        }
        Ok(n as usize)
    }

    pub fn bytes(&mut self) -> Result<&'a [u8], String> {
        let n = self.length(1)?;
        self.take(n)
    }

    pub fn f64s(&mut self) -> Result<Vec<f64>, String> {
        let n = self.length(8)?;
        (0..n).map(|_| self.f64()).collect()
    }

    pub fn finish(&self) -> Result<(), String> {
        if self.position == self.bytes.len() {
            Ok(())
        } else {
            Err(format!("{} bytes left over after the state", self.bytes.len() - self.position))
        }
    }
}

/// Wraps a payload in the header and checksum.
pub fn seal(identifier: &str, guid: &str, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(payload.len() + 64);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    for text in [identifier, guid] {
        out.extend_from_slice(&(text.len() as u32).to_le_bytes());
        out.extend_from_slice(text.as_bytes());
    }
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(payload);
    let checksum = crc32fast::hash(&out);
    out.extend_from_slice(&checksum.to_le_bytes());
    out
}

/// Checks header, length and checksum, and returns the payload.
pub fn unseal<'a>(identifier: &str, guid: &str, bytes: &'a [u8]) -> Result<&'a [u8], String> {
    if bytes.len() < MAGIC.len() + 2 + 4 + 4 + 8 + 4 {
        return Err(format!("{} bytes are too few to be a serialized FMU state", bytes.len()));
    }
    if &bytes[..8] != MAGIC {
        return Err("the bytes are not a serialized FMU state of this framework (wrong magic)".into());
    }
    let (body, tail) = bytes.split_at(bytes.len() - 4);
    let stored = u32::from_le_bytes(tail.try_into().expect("4 bytes"));
    let mut r = StateReader::new(&body[8..]);
    let version = u16::from_le_bytes(r.array()?);
    if version != FORMAT_VERSION {
        return Err(format!("state format version {version}; this FMU reads version {FORMAT_VERSION}"));
    }
    for (what, expected) in [("model identifier", identifier), ("GUID", guid)] {
        let n = r.u32()? as usize;
        let found = r.take(n)?;
        if found != expected.as_bytes() {
            return Err(format!("the state belongs to {what} '{}', not '{expected}'", String::from_utf8_lossy(found)));
        }
    }
    let n = r.u64()?;
    let left = body.len() - 8 - r.position;
    if n != left as u64 {
        return Err(format!("payload length {n} does not match the {left} bytes present"));
    }
    let computed = crc32fast::hash(body);
    if computed != stored {
        return Err(format!("checksum mismatch (stored {stored:08x}, computed {computed:08x}): the bytes are damaged"));
    }
    Ok(&body[8 + r.position..])
}

#[cfg(test)]
mod tests {
    use super::{StateReader, StateWriter, seal, unseal};

    /// The shortest state is a header with empty names, an empty payload and the checksum: 30 bytes,
    /// which unseal takes; one byte fewer is refused as too few before anything is read.
    #[test]
    fn the_shortest_state_is_its_header_and_checksum() {
        let shortest = seal("", "", &[]);
        assert_eq!(shortest.len(), 30);
        assert_eq!(unseal("", "", &shortest), Ok(&[][..]));
        let e = unseal("", "", &shortest[..29]).unwrap_err();
        assert!(e.contains("29 bytes are too few"), "{e}");
    }

    /// What the writer writes the reader reads back, in order, and nothing more: the String variables'
    /// bytes (no FMU of the workspace has one) among them.
    #[test]
    fn every_field_reads_back() {
        let mut w = StateWriter::new();
        w.bytes(b"a string");
        w.f64(-2.5);
        w.bytes(b"");
        w.f64s(&[1.0, f64::MIN_POSITIVE]);
        w.bool(true);
        w.u64(u64::MAX - 1);
        w.i32(-3);
        w.u32(7);
        w.u8(9);
        let bytes = w.into_bytes();
        let mut r = StateReader::new(&bytes);
        assert_eq!(r.bytes().unwrap(), b"a string");
        assert_eq!(r.f64().unwrap(), -2.5);
        assert_eq!(r.bytes().unwrap(), b"");
        assert_eq!(r.f64s().unwrap(), vec![1.0, f64::MIN_POSITIVE]);
        assert!(r.bool().unwrap());
        assert_eq!((r.u64().unwrap(), r.i32().unwrap(), r.u32().unwrap(), r.u8().unwrap()), (u64::MAX - 1, -3, 7, 9));
        assert!(r.finish().is_ok());
    }

    /// A length that claims more than is left is refused before anything is taken, and bytes a model
    /// did not read are refused at the end.
    #[test]
    fn damaged_lengths_and_left_over_bytes_are_refused() {
        let mut w = StateWriter::new();
        w.bytes(b"abcd");
        let mut bytes = w.into_bytes();
        bytes.pop();
        let e = StateReader::new(&bytes).bytes().unwrap_err();
        assert_eq!(e, "length 4 exceeds the 3 bytes left");
        let mut r = StateReader::new(&[1, 2, 3]);
        r.u8().unwrap();
        assert_eq!(r.finish().unwrap_err(), "2 bytes left over after the state");
    }
}
