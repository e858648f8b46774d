//! A little-endian CDR (XCDR1, `CDR_LE`) writer: the serialization of ROS 2
//! messages on DDS and in rosbag2 files. Each value is aligned to its own
//! size, counted from the end of the 4-byte encapsulation header; a string
//! is its length with the terminating NUL, its bytes and the NUL; a
//! sequence is its length and its elements; a fixed array is its elements.

/// One message being written.
#[derive(Debug, Clone)]
pub struct Cdr {
    buf: Vec<u8>,
}

/// The encapsulation header of little-endian plain CDR.
pub const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

impl Default for Cdr {
    fn default() -> Self {
        Self::new()
    }
}

impl Cdr {
    pub fn new() -> Self {
        let mut buf = Vec::with_capacity(256);
        buf.extend_from_slice(&CDR_LE);
        Cdr { buf }
    }

    fn align(&mut self, n: usize) {
        while !(self.buf.len() - CDR_LE.len()).is_multiple_of(n) {
            self.buf.push(0);
        }
    }

    pub fn u8(&mut self, v: u8) -> &mut Self {
        self.buf.push(v);
        self
    }

    pub fn i8(&mut self, v: i8) -> &mut Self {
        self.buf.push(v as u8);
        self
    }

    pub fn bool(&mut self, v: bool) -> &mut Self {
        self.u8(v as u8)
    }

    pub fn i32(&mut self, v: i32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub fn f32(&mut self, v: f32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub fn string(&mut self, s: &str) -> &mut Self {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
        self
    }

    /// The length of a sequence (its elements follow).
    pub fn seq_len(&mut self, n: usize) -> &mut Self {
        self.u32(n as u32)
    }

    /// A sequence of bytes (`uint8[]`, `int8[]`).
    pub fn bytes(&mut self, b: &[u8]) -> &mut Self {
        self.seq_len(b.len());
        self.buf.extend_from_slice(b);
        self
    }

    pub fn finish(self) -> Vec<u8> {
        self.buf
    }

    pub fn len(&self) -> usize {
        self.buf.len()
    }

    pub fn is_empty(&self) -> bool {
        self.buf.len() == CDR_LE.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bytes of `std_msgs/Header` (stamp 1.5 s, frame "map") followed
    /// by a float64, as the CDR rules give them.
    #[test]
    fn alignment_counts_from_after_the_header() {
        let mut c = Cdr::new();
        c.i32(1).u32(500_000_000).string("map").f64(2.0);
        let b = c.finish();
        assert_eq!(&b[..4], &CDR_LE);
        assert_eq!(&b[4..8], &1i32.to_le_bytes());
        assert_eq!(&b[8..12], &500_000_000u32.to_le_bytes());
        assert_eq!(&b[12..16], &4u32.to_le_bytes(), "length with the NUL");
        assert_eq!(&b[16..20], b"map\0");
        // 16 bytes written after the header: the float64 needs no padding.
        assert_eq!(&b[20..28], &2.0f64.to_le_bytes());
        let mut c = Cdr::new();
        c.u8(7).f64(1.0);
        let b = c.finish();
        assert_eq!(b.len(), 4 + 8 + 8, "7 bytes of padding after one byte");
        assert_eq!(&b[5..12], &[0; 7]);
    }
}
