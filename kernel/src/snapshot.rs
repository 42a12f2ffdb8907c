//! The snapshot format and the state hash, shared by every engine.
//!
//! # Snapshot layout (format version 1)
//!
//! All integers and floats are little-endian; floats are written as their exact IEEE-754 bits.
//!
//! | offset | size | field                                                                  |
//! |-------:|-----:|------------------------------------------------------------------------|
//! | 0      | 8    | magic `b"TAPSIMSS"`                                                    |
//! | 8      | 4    | format version `u32` ([`FORMAT_VERSION`])                              |
//! | 12     | 4    | engine tag `u32` ([`ENGINE_MC`], [`ENGINE_DMD`])                       |
//! | 16     | 8    | payload length `L` in bytes, `u64`                                     |
//! | 24     | 8    | configuration digest `u64` (engine-defined, FNV-1a 64)                 |
//! | 32     | L    | payload (engine-defined)                                               |
//! | 32 + L | 8    | checksum: FNV-1a 64 of bytes `0 .. 32 + L`, `u64`                      |
//!
//! Reading checks, in this order and before anything else is decoded: the length covers a header
//! ([`Error::SnapshotTruncated`]), the magic ([`Error::SnapshotCorrupt`]), the version
//! ([`Error::SnapshotVersion`]: a later format may checksum differently, so it is read first), the
//! engine ([`Error::SnapshotIncompatible`]), the total length (shorter:
//! [`Error::SnapshotTruncated`], longer: [`Error::SnapshotCorrupt`]), the checksum
//! ([`Error::SnapshotCorrupt`]) and then the digest ([`Error::SnapshotIncompatible`]: an intact
//! snapshot of another configuration). Changing any single byte always changes FNV-1a 64, so every
//! one-byte corruption is caught.
//!
//! # State hash
//!
//! [`Fnv64`] hashes the bits of a state in an order each engine documents. Floats go through
//! [`Fnv64::f64`], which maps −0.0 to +0.0 and every NaN to one quiet NaN, so that equal values hash
//! equally.

use crate::Error;

/// First eight bytes of every snapshot.
pub const MAGIC: [u8; 8] = *b"TAPSIMSS";
/// The snapshot format version this kernel writes and reads.
pub const FORMAT_VERSION: u32 = 1;
/// Engine tag of the hard-sphere Monte Carlo engine.
pub const ENGINE_MC: u32 = 1;
/// Engine tag reserved for the soft-sphere DMD engine.
pub const ENGINE_DMD: u32 = 2;
/// Bytes before the payload.
pub const HEADER_LEN: usize = 32;
/// Bytes of the checksum after the payload.
pub const CHECKSUM_LEN: usize = 8;

/// Size of a whole snapshot with a payload of `payload` bytes.
pub const fn snapshot_len(payload: usize) -> usize {
    HEADER_LEN + payload + CHECKSUM_LEN
}

// ---- FNV-1a 64 ------------------------------------------------------------------------------

/// FNV-1a 64: the state hash and the snapshot checksum. Integers are fed little-endian.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fnv64(u64);

impl Default for Fnv64 {
    fn default() -> Self {
        Self::new()
    }
}

impl Fnv64 {
    const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;

    /// A hasher at the FNV-1a 64 offset basis.
    pub const fn new() -> Self {
        Fnv64(Self::OFFSET)
    }

    /// Feeds raw bytes.
    #[inline]
    pub fn bytes(&mut self, bytes: &[u8]) -> &mut Self {
        let mut h = self.0;
        for &b in bytes {
            h ^= u64::from(b);
            h = h.wrapping_mul(Self::PRIME);
        }
        self.0 = h;
        self
    }

    /// Feeds a `u32`, little-endian.
    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.bytes(&v.to_le_bytes())
    }

    /// Feeds a `u64`, little-endian.
    pub fn u64(&mut self, v: u64) -> &mut Self {
        self.bytes(&v.to_le_bytes())
    }

    /// Feeds a `u128`, little-endian.
    pub fn u128(&mut self, v: u128) -> &mut Self {
        self.bytes(&v.to_le_bytes())
    }

    /// Feeds a `bool` as one `u32` (0 or 1).
    pub fn bool(&mut self, v: bool) -> &mut Self {
        self.u32(u32::from(v))
    }

    /// Feeds the bits of `v` canonicalized: −0.0 as +0.0, every NaN as the one quiet NaN.
    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.u64(canonical_bits(v))
    }

    /// The hash so far.
    pub fn finish(&self) -> u64 {
        self.0
    }
}

/// The bits of `v` with −0.0 mapped to +0.0 and every NaN to `f64::NAN`.
pub fn canonical_bits(v: f64) -> u64 {
    if v == 0.0 {
        0
    } else if v.is_nan() {
        f64::NAN.to_bits()
    } else {
        v.to_bits()
    }
}

/// FNV-1a 64 of `bytes`.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    Fnv64::new().bytes(bytes).finish()
}

// ---- writer ---------------------------------------------------------------------------------

/// Writes little-endian values into a caller's buffer. Running out of room never panics: the
/// writer stops writing and [`Writer::finish`] reports [`Error::BufferTooSmall`].
#[derive(Debug)]
pub struct Writer<'b> {
    buf: &'b mut [u8],
    pos: usize,
    overflow: bool,
}

impl<'b> Writer<'b> {
    /// A writer at the start of `buf`.
    pub fn new(buf: &'b mut [u8]) -> Self {
        Writer {
            buf,
            pos: 0,
            overflow: false,
        }
    }

    /// Bytes written so far.
    pub fn position(&self) -> usize {
        self.pos
    }

    /// Writes raw bytes.
    pub fn bytes(&mut self, bytes: &[u8]) -> &mut Self {
        let end = self.pos.checked_add(bytes.len());
        match end.and_then(|end| self.buf.get_mut(self.pos..end)) {
            Some(dst) if !self.overflow => {
                dst.copy_from_slice(bytes);
                self.pos += bytes.len();
            }
            _ => self.overflow = true,
        }
        self
    }

    /// Writes a `u32`.
    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.bytes(&v.to_le_bytes())
    }

    /// Writes a `u64`.
    pub fn u64(&mut self, v: u64) -> &mut Self {
        self.bytes(&v.to_le_bytes())
    }

    /// Writes a `u128`.
    pub fn u128(&mut self, v: u128) -> &mut Self {
        self.bytes(&v.to_le_bytes())
    }

    /// Writes a `bool` as one `u32` (0 or 1).
    pub fn bool(&mut self, v: bool) -> &mut Self {
        self.u32(u32::from(v))
    }

    /// Writes the exact bits of `v` (no canonicalization: a snapshot restores bit for bit).
    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.u64(v.to_bits())
    }

    /// Bytes written.
    ///
    /// # Errors
    /// [`Error::BufferTooSmall`] if a write did not fit.
    pub fn finish(self) -> Result<usize, Error> {
        if self.overflow {
            Err(Error::BufferTooSmall)
        } else {
            Ok(self.pos)
        }
    }
}

// ---- sink -----------------------------------------------------------------------------------

/// Where an engine feeds its state field by field: the state hash ([`Fnv64`], floats
/// canonicalized) or a snapshot ([`Writer`], exact bits). An engine writes the order of its fields
/// once, for both.
pub trait Sink {
    /// Feeds a `u32`.
    fn u32(&mut self, v: u32) -> &mut Self;
    /// Feeds a `u64`.
    fn u64(&mut self, v: u64) -> &mut Self;
    /// Feeds a `u128`.
    fn u128(&mut self, v: u128) -> &mut Self;
    /// Feeds an `f64`.
    fn f64(&mut self, v: f64) -> &mut Self;
}

/// [`Sink`] for a type whose inherent methods of the same names do the work.
macro_rules! sink {
    ($t:ty) => {
        impl Sink for $t {
            fn u32(&mut self, v: u32) -> &mut Self {
                <$t>::u32(self, v)
            }
            fn u64(&mut self, v: u64) -> &mut Self {
                <$t>::u64(self, v)
            }
            fn u128(&mut self, v: u128) -> &mut Self {
                <$t>::u128(self, v)
            }
            fn f64(&mut self, v: f64) -> &mut Self {
                <$t>::f64(self, v)
            }
        }
    };
}

sink!(Fnv64);
sink!(Writer<'_>);

// ---- reader ---------------------------------------------------------------------------------

/// Reads little-endian values from a byte slice. Reading past the end is
/// [`Error::SnapshotCorrupt`]: a reader only ever sees a payload whose length the header already
/// vouched for, so running out means the contents disagree with their own layout.
#[derive(Clone, Debug)]
pub struct Reader<'b> {
    bytes: &'b [u8],
}

impl<'b> Reader<'b> {
    /// A reader over `bytes`.
    pub fn new(bytes: &'b [u8]) -> Self {
        Reader { bytes }
    }

    /// Bytes not yet read.
    pub fn remaining(&self) -> usize {
        self.bytes.len()
    }

    /// The next `n` bytes.
    ///
    /// # Errors
    /// [`Error::SnapshotCorrupt`] if fewer remain.
    pub fn take(&mut self, n: usize) -> Result<&'b [u8], Error> {
        if n > self.bytes.len() {
            return Err(Error::SnapshotCorrupt);
        }
        let (head, tail) = self.bytes.split_at(n);
        self.bytes = tail;
        Ok(head)
    }

    fn array<const K: usize>(&mut self) -> Result<[u8; K], Error> {
        let mut a = [0u8; K];
        a.copy_from_slice(self.take(K)?);
        Ok(a)
    }

    /// Reads a `u32`.
    ///
    /// # Errors
    /// [`Error::SnapshotCorrupt`] past the end.
    pub fn u32(&mut self) -> Result<u32, Error> {
        self.array().map(u32::from_le_bytes)
    }

    /// Reads a `u64`.
    ///
    /// # Errors
    /// [`Error::SnapshotCorrupt`] past the end.
    pub fn u64(&mut self) -> Result<u64, Error> {
        self.array().map(u64::from_le_bytes)
    }

    /// Reads a `u128`.
    ///
    /// # Errors
    /// [`Error::SnapshotCorrupt`] past the end.
    pub fn u128(&mut self) -> Result<u128, Error> {
        self.array().map(u128::from_le_bytes)
    }

    /// Reads a `bool` written by [`Writer::bool`].
    ///
    /// # Errors
    /// [`Error::SnapshotCorrupt`] past the end or for a value other than 0 or 1.
    pub fn bool(&mut self) -> Result<bool, Error> {
        match self.u32()? {
            0 => Ok(false),
            1 => Ok(true),
            _ => Err(Error::SnapshotCorrupt),
        }
    }

    /// Reads an `f64` from its bits.
    ///
    /// # Errors
    /// [`Error::SnapshotCorrupt`] past the end.
    pub fn f64(&mut self) -> Result<f64, Error> {
        self.u64().map(f64::from_bits)
    }

    /// Checks that everything was read.
    ///
    /// # Errors
    /// [`Error::SnapshotCorrupt`] if bytes remain.
    pub fn finish(self) -> Result<(), Error> {
        if self.bytes.is_empty() {
            Ok(())
        } else {
            Err(Error::SnapshotCorrupt)
        }
    }
}

// ---- header ---------------------------------------------------------------------------------

/// The fixed fields in front of a snapshot's payload.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Header {
    /// Format version.
    pub version: u32,
    /// Engine tag ([`ENGINE_MC`], [`ENGINE_DMD`]).
    pub engine: u32,
    /// Payload length in bytes.
    pub payload_len: u64,
    /// The engine's digest of the configuration the snapshot was written under.
    pub digest: u64,
}

impl Header {
    /// Parses the header of `bytes` without checking the length of the rest or the checksum.
    ///
    /// # Errors
    /// [`Error::SnapshotTruncated`] if `bytes` is shorter than a header, [`Error::SnapshotCorrupt`]
    /// for a wrong magic.
    pub fn parse(bytes: &[u8]) -> Result<Header, Error> {
        let head = bytes.get(..HEADER_LEN).ok_or(Error::SnapshotTruncated)?;
        let mut r = Reader::new(head);
        if r.take(MAGIC.len())? != MAGIC {
            return Err(Error::SnapshotCorrupt);
        }
        Ok(Header {
            version: r.u32()?,
            engine: r.u32()?,
            payload_len: r.u64()?,
            digest: r.u64()?,
        })
    }
}

/// Writes a whole snapshot into the start of `out`: the header, the payload that `payload` writes
/// (exactly `payload_len` bytes), and the checksum. Returns the bytes written,
/// [`snapshot_len`]`(payload_len)`.
///
/// # Errors
/// [`Error::BufferTooSmall`] if `out` is shorter than that; nothing is written then.
pub fn write(
    out: &mut [u8],
    engine: u32,
    digest: u64,
    payload_len: usize,
    payload: impl FnOnce(&mut Writer<'_>),
) -> Result<usize, Error> {
    let total = HEADER_LEN
        .checked_add(payload_len)
        .and_then(|n| n.checked_add(CHECKSUM_LEN))
        .ok_or(Error::BufferTooSmall)?;
    let out = out.get_mut(..total).ok_or(Error::BufferTooSmall)?;
    let (body, sum) = out.split_at_mut(total - CHECKSUM_LEN);
    let mut w = Writer::new(body);
    w.bytes(&MAGIC)
        .u32(FORMAT_VERSION)
        .u32(engine)
        .u64(payload_len as u64)
        .u64(digest);
    payload(&mut w);
    // The payload must fill exactly the room it announced; anything else is an engine bug.
    if w.finish()? != total - CHECKSUM_LEN {
        return Err(Error::BufferTooSmall);
    }
    sum.copy_from_slice(&fnv1a64(body).to_le_bytes());
    Ok(total)
}

/// Validates a whole snapshot of engine `engine` and configuration digest `digest` and returns a
/// reader over its payload. The order of the checks is in the [module docs](self).
///
/// # Errors
/// [`Error::SnapshotTruncated`], [`Error::SnapshotCorrupt`], [`Error::SnapshotVersion`],
/// [`Error::SnapshotIncompatible`].
pub fn open(bytes: &[u8], engine: u32, digest: u64) -> Result<Reader<'_>, Error> {
    let header = Header::parse(bytes)?;
    if header.version != FORMAT_VERSION {
        return Err(Error::SnapshotVersion);
    }
    if header.engine != engine {
        return Err(Error::SnapshotIncompatible);
    }
    let total = usize::try_from(header.payload_len)
        .ok()
        .and_then(|n| n.checked_add(HEADER_LEN + CHECKSUM_LEN))
        .ok_or(Error::SnapshotCorrupt)?;
    if bytes.len() < total {
        return Err(Error::SnapshotTruncated);
    }
    if bytes.len() > total {
        return Err(Error::SnapshotCorrupt);
    }
    let (body, sum) = bytes.split_at(total - CHECKSUM_LEN);
    if fnv1a64(body).to_le_bytes() != sum {
        return Err(Error::SnapshotCorrupt);
    }
    if header.digest != digest {
        return Err(Error::SnapshotIncompatible);
    }
    Ok(Reader::new(&body[HEADER_LEN..]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv_reference_vectors() {
        // Published FNV-1a 64 test vectors.
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn signed_zero_and_nan_hash_alike() {
        assert_eq!(
            Fnv64::new().f64(-0.0).finish(),
            Fnv64::new().f64(0.0).finish()
        );
        let other_nan = f64::from_bits(f64::NAN.to_bits() | 1);
        assert_eq!(
            Fnv64::new().f64(other_nan).finish(),
            Fnv64::new().f64(f64::NAN).finish()
        );
        assert_ne!(
            Fnv64::new().f64(1.0).finish(),
            Fnv64::new().f64(-1.0).finish()
        );
    }

    fn sample(out: &mut [u8]) -> Result<usize, Error> {
        write(out, ENGINE_MC, 77, 13, |w| {
            w.u32(5).f64(-0.0).bytes(&[9]);
        })
    }

    #[test]
    fn round_trip_and_checks() {
        let mut buf = [0u8; 64];
        let n = sample(&mut buf).unwrap();
        assert_eq!(n, snapshot_len(13));
        let bytes = &buf[..n];
        let mut r = open(bytes, ENGINE_MC, 77).unwrap();
        assert_eq!(r.u32(), Ok(5));
        assert_eq!(r.f64().map(f64::to_bits), Ok((-0.0f64).to_bits()));
        assert_eq!(r.take(1), Ok(&[9u8][..]));
        assert_eq!(r.finish(), Ok(()));
        assert_eq!(
            open(bytes, ENGINE_DMD, 77).err(),
            Some(Error::SnapshotIncompatible)
        );
        assert_eq!(
            open(bytes, ENGINE_MC, 78).err(),
            Some(Error::SnapshotIncompatible)
        );
        for len in 0..n {
            assert_eq!(
                open(&bytes[..len], ENGINE_MC, 77).err(),
                Some(Error::SnapshotTruncated),
                "length {len}"
            );
        }
        assert_eq!(
            open(&buf[..n + 1], ENGINE_MC, 77).err(),
            Some(Error::SnapshotCorrupt)
        );
        for i in 0..n {
            let mut bad = [0u8; 64];
            bad[..n].copy_from_slice(bytes);
            bad[i] ^= 0x10;
            assert!(open(&bad[..n], ENGINE_MC, 77).is_err(), "byte {i}");
        }
    }

    #[test]
    fn short_buffer_is_refused_untouched() {
        let mut buf = [0xaau8; 52];
        assert_eq!(sample(&mut buf), Err(Error::BufferTooSmall));
        assert!(buf.iter().all(|&b| b == 0xaa));
        // A payload writer that overruns its announced length is refused.
        let mut big = [0u8; 128];
        let r = write(&mut big, ENGINE_MC, 0, 2, |w| {
            w.u64(1);
        });
        assert_eq!(r, Err(Error::BufferTooSmall));
    }

    #[test]
    fn reader_past_end_and_bools() {
        let mut r = Reader::new(&[2, 0, 0, 0, 1]);
        assert_eq!(r.bool(), Err(Error::SnapshotCorrupt));
        assert_eq!(r.u32(), Err(Error::SnapshotCorrupt));
        assert_eq!(r.remaining(), 1);
    }
}
