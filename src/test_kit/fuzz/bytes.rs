//! Input decoding for the fuzz harnesses: a byte cursor that yields zeros once the data is
//! exhausted, so that every input, however short, decodes to a whole call sequence.

use libc::c_int;

pub struct Bytes<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Bytes<'a> {
    pub fn new(data: &'a [u8]) -> Self {
        Bytes { data, pos: 0 }
    }
    pub fn done(&self) -> bool {
        self.pos >= self.data.len()
    }
    pub fn u8(&mut self) -> u8 {
        let b = self.data.get(self.pos).copied().unwrap_or(0);
        self.pos += 1;
        b
    }
    pub fn u16(&mut self) -> u16 {
        u16::from_le_bytes([self.u8(), self.u8()])
    }
    pub fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }
    pub fn u64(&mut self) -> u64 {
        (self.u32() as u64) | ((self.u32() as u64) << 32)
    }
    pub fn bool(&mut self) -> bool {
        self.u8() & 1 == 1
    }
    /// An index below n (n > 0).
    pub fn below(&mut self, n: usize) -> usize {
        self.u8() as usize % n
    }
    /// A few raw bytes for strings and serialized-state mutations.
    pub fn take(&mut self, n: usize) -> &'a [u8] {
        let start = self.pos.min(self.data.len());
        let end = (start + n).min(self.data.len());
        self.pos = start + n;
        &self.data[start..end]
    }

    /// A Real: mostly near `typical`, often a special value, sometimes arbitrary bits.
    pub fn real(&mut self, typical: f64) -> f64 {
        const SPECIAL: [f64; 16] = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            5e-324,
            1e300,
            -1e300,
            1e-300,
            1e15,
            0.5,
        ];
        match self.u8() % 8 {
            0 | 1 => typical,
            2 => typical * (1.0 + (self.u8() as f64 - 128.0) / 64.0),
            3 => typical * 10f64.powi(self.u8() as i32 % 40 - 20),
            4 | 5 => SPECIAL[self.below(SPECIAL.len())],
            6 => (self.u16() as f64 - 32768.0) / 1024.0,
            _ => f64::from_bits(self.u64()),
        }
    }

    pub fn integer(&mut self) -> c_int {
        const SPECIAL: [c_int; 8] = [0, 1, 2, 3, -1, 4, c_int::MIN, c_int::MAX];
        match self.u8() % 4 {
            0..=2 => SPECIAL[self.below(SPECIAL.len())],
            _ => self.u32() as c_int,
        }
    }
}
