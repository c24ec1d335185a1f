//! Decoding fuzz bytes into the core's inputs: every f32 bit pattern (NaN, infinities,
//! subnormals, huge values) is reachable.

/// Reads f32s and bytes from the fuzzer's input; zeros once it runs out.
pub struct Bytes<'a> {
    data: &'a [u8],
}

impl<'a> Bytes<'a> {
    /// Over `data`.
    pub fn new(data: &'a [u8]) -> Self {
        Self { data }
    }

    /// True when nothing is left.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// The next byte.
    pub fn u8(&mut self) -> u8 {
        match self.data.split_first() {
            Some((b, rest)) => {
                self.data = rest;
                *b
            }
            None => 0,
        }
    }

    /// The next f32 (raw bits, little endian).
    pub fn f32(&mut self) -> f32 {
        let mut b = [0u8; 4];
        for x in &mut b {
            *x = self.u8();
        }
        f32::from_le_bytes(b)
    }

    /// The next 3-vector.
    pub fn vec3(&mut self) -> ofcore::Vec3 {
        ofcore::Vec3::new(self.f32(), self.f32(), self.f32())
    }
}

/// True when every component is finite.
pub fn finite(v: &[f32]) -> bool {
    v.iter().all(|x| x.is_finite())
}
