//! A small, explicit, little-endian byte format for FMU states: the same bytes on every
//! platform, read back with bounds checks so truncated or foreign data is an error, never UB.

#[derive(Debug, Default)]
pub struct Writer {
    pub bytes: Vec<u8>,
}

impl Writer {
    pub fn f64(&mut self, v: f64) {
        self.bytes.extend_from_slice(&v.to_bits().to_le_bytes());
    }
    pub fn u64(&mut self, v: u64) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    pub fn u32(&mut self, v: u32) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    pub fn i32(&mut self, v: i32) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    pub fn u8(&mut self, v: u8) {
        self.bytes.push(v);
    }
    pub fn str(&mut self, s: &str) {
        self.u32(s.len() as u32);
        self.bytes.extend_from_slice(s.as_bytes());
    }
    pub fn f64s(&mut self, v: &[f64]) {
        self.u32(v.len() as u32);
        v.iter().for_each(|&x| self.f64(x));
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct ReadError(pub String);

pub struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    pub fn new(bytes: &'a [u8]) -> Self {
        Reader { bytes, pos: 0 }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], ReadError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.bytes.len());
        let end = end.ok_or_else(|| {
            ReadError(format!(
                "truncated: {n} bytes wanted at offset {}",
                self.pos
            ))
        })?;
        let s = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(s)
    }

    pub fn f64(&mut self) -> Result<f64, ReadError> {
        Ok(f64::from_bits(u64::from_le_bytes(
            self.take(8)?.try_into().unwrap(),
        )))
    }
    pub fn u64(&mut self) -> Result<u64, ReadError> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    pub fn u32(&mut self) -> Result<u32, ReadError> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }
    pub fn i32(&mut self) -> Result<i32, ReadError> {
        Ok(i32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }
    pub fn u8(&mut self) -> Result<u8, ReadError> {
        Ok(self.take(1)?[0])
    }
    pub fn str(&mut self) -> Result<String, ReadError> {
        let n = self.u32()? as usize;
        String::from_utf8(self.take(n)?.to_vec())
            .map_err(|_| ReadError("a string is not UTF-8".into()))
    }
    /// A vector whose length must be `expected` (the model's own dimension).
    pub fn f64s_exact(&mut self, expected: usize) -> Result<Vec<f64>, ReadError> {
        let n = self.u32()? as usize;
        if n != expected {
            return Err(ReadError(format!(
                "a vector has {n} entries, the model has {expected}"
            )));
        }
        (0..n).map(|_| self.f64()).collect()
    }
    pub fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }
}

/// FNV-1a 64: a checksum against accidental corruption (not an authenticity check).
pub fn checksum(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_rejects_truncation() {
        let mut w = Writer::default();
        w.f64(-0.0);
        w.str("FlexibleArm");
        w.f64s(&[1.0, f64::MIN_POSITIVE]);
        let mut r = Reader::new(&w.bytes);
        assert_eq!(r.f64().unwrap().to_bits(), (-0.0f64).to_bits());
        assert_eq!(r.str().unwrap(), "FlexibleArm");
        assert_eq!(r.f64s_exact(2).unwrap(), vec![1.0, f64::MIN_POSITIVE]);
        assert_eq!(r.remaining(), 0);
        for cut in 0..w.bytes.len() {
            let mut r = Reader::new(&w.bytes[..cut]);
            let whole = r.f64().and_then(|_| r.str()).and_then(|_| r.f64s_exact(2));
            assert!(whole.is_err(), "a cut at {cut} must not read whole");
        }
    }

    #[test]
    fn huge_lengths_are_refused_without_allocating() {
        let mut w = Writer::default();
        w.u32(u32::MAX);
        assert!(Reader::new(&w.bytes).str().is_err());
        assert!(Reader::new(&w.bytes).f64s_exact(16).is_err());
    }
}
