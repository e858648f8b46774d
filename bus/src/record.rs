//! The bus recording `bus.rec`: every message the world saw on the fleet's
//! services, with its service, the world's tick and the receive time.
//!
//! Layout: the 8 bytes `ISOFLREC`, then records, each
//! `[length: u32 LE][CRC-32 of the bytes: u32 LE][bytes]`, the bytes a
//! bincode 2 (standard configuration) encoding. The first record is the
//! [`Header`] (format version, mode, the full scenario file); every later
//! one a [`Frame`]. The writer flushes once per tick, so a run killed
//! mid-way leaves every whole frame up to its last tick readable, and the
//! reader says exactly where a cut or damaged record starts.
//!
//! Fixed-size arrays are written only up to their count (`n`, `n_active`,
//! `curve_len`); the rest reads back as the empty entry the senders fill
//! them with.

use crate::msg::coordinator_status::MAX_CURVE;
use crate::msg::{
    Command, FaultSignal, Report, SetpointEntry, SetpointFrame, StatusMsg, TruthFrame, VehicleTruth,
};
use bincode::de::Decoder;
use bincode::enc::Encoder;
use bincode::error::{DecodeError, EncodeError};
use bincode::{Decode, Encode};
use fleet_common::scenario::MAX_VEHICLES;
use std::fmt;
use std::fs::File;
use std::io::{self, BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

/// The first bytes of every recording.
pub const MAGIC: &[u8; 8] = b"ISOFLREC";
/// Format version; a reader refuses any other.
pub const VERSION: u32 = 3;
/// No record of ours is near this; a larger length means a damaged file.
const MAX_RECORD: usize = 1 << 20;

fn config() -> bincode::config::Configuration {
    bincode::config::standard()
}

/// What the recording was made of.
#[derive(Debug, Clone, PartialEq, Encode, Decode)]
pub struct Header {
    pub version: u32,
    /// `lockstep` or `realtime`.
    pub mode: String,
    pub speed: f64,
    pub fleet: String,
    /// The scenario file every process of the run read, verbatim (TOML).
    pub scenario_toml: String,
}

/// The fleet's services (the payload's variant says which).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Service {
    Truth,
    Report,
    Setpoint,
    Command,
    Status,
    Fault,
    FaultAck,
}

impl Service {
    pub fn name(self) -> &'static str {
        match self {
            Service::Truth => crate::ipc::TRUTH.name,
            Service::Report => crate::ipc::REPORT.name,
            Service::Setpoint => crate::ipc::SETPOINT.name,
            Service::Command => crate::ipc::COMMAND.name,
            Service::Status => crate::ipc::STATUS.name,
            Service::Fault => crate::ipc::FAULT.name,
            Service::FaultAck => crate::ipc::FAULT_ACK.name,
        }
    }
}

/// One message, as it was on the bus. (Frames live one at a time, on the
/// stack of the writer or the reader; boxing the large variants would
/// allocate per message for nothing.)
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq, Encode, Decode)]
pub enum Payload {
    Truth(TruthFrame),
    Report(Report),
    Setpoint(SetpointFrame),
    Command(Command),
    Status(StatusMsg),
    Fault(FaultSignal),
    FaultAck(FaultSignal),
}

impl Payload {
    pub fn service(&self) -> Service {
        match self {
            Payload::Truth(_) => Service::Truth,
            Payload::Report(_) => Service::Report,
            Payload::Setpoint(_) => Service::Setpoint,
            Payload::Command(_) => Service::Command,
            Payload::Status(_) => Service::Status,
            Payload::Fault(_) => Service::Fault,
            Payload::FaultAck(_) => Service::FaultAck,
        }
    }
}

/// One recorded message.
#[derive(Debug, Clone, PartialEq, Encode, Decode)]
pub struct Frame {
    /// The world's tick when it received (or sent) the message.
    pub tick: u64,
    /// Receive time, CLOCK_MONOTONIC ns (the send time for the world's own).
    pub recv_ns: u64,
    /// The sender's iceoryx2 node id (0 for the world's own messages).
    pub sender: u128,
    /// Whether the world accepted it (valid, plausible tick, rightful sender).
    pub accepted: bool,
    pub payload: Payload,
}

/// Why a recording cannot be read (further).
#[derive(Debug)]
pub enum RecordError {
    Io {
        path: PathBuf,
        err: io::Error,
    },
    NotARecording(PathBuf),
    Version(u32),
    /// The file ends inside a record.
    Truncated {
        record: u64,
        offset: u64,
        wanted: u64,
        have: u64,
    },
    /// A record's bytes do not check out.
    Corrupt {
        record: u64,
        offset: u64,
        why: String,
    },
}

impl fmt::Display for RecordError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RecordError::Io { path, err } => write!(f, "{}: {err}", path.display()),
            RecordError::NotARecording(p) => write!(
                f,
                "{}: not a bus recording (it does not start with `ISOFLREC`)",
                p.display()
            ),
            RecordError::Version(v) => write!(
                f,
                "recording format version {v}; this build reads version {VERSION}"
            ),
            RecordError::Truncated {
                record,
                offset,
                wanted,
                have,
            } => write!(
                f,
                "the recording is truncated: record {record} at byte {offset} needs {wanted} \
                 bytes, the file has {have} more (a run killed mid-write? every record \
                 before it is whole)"
            ),
            RecordError::Corrupt {
                record,
                offset,
                why,
            } => write!(
                f,
                "the recording is corrupt at record {record} (byte {offset}): {why}"
            ),
        }
    }
}

impl std::error::Error for RecordError {}

/// CRC-32 (IEEE 802.3, reflected, as in zlib and PNG).
pub fn crc32(bytes: &[u8]) -> u32 {
    crc32fast::hash(bytes)
}

/// Appends records to a recording, buffered; [`Writer::flush`] once per tick.
#[derive(Debug)]
pub struct Writer {
    out: BufWriter<File>,
    buf: Vec<u8>,
    pub frames: u64,
    pub bytes: u64,
}

impl Writer {
    /// Creates (truncates) `path` and writes the magic and the header.
    pub fn create(path: &Path, header: &Header) -> io::Result<Writer> {
        let file = File::create(path)?;
        fleet_common::rundir::log_write(path);
        let mut w = Writer {
            out: BufWriter::with_capacity(256 * 1024, file),
            buf: Vec::with_capacity(16 * 1024),
            frames: 0,
            bytes: MAGIC.len() as u64,
        };
        w.out.write_all(MAGIC)?;
        w.record(header)?;
        w.frames = 0;
        w.flush()?;
        Ok(w)
    }

    fn record<T: Encode>(&mut self, value: &T) -> io::Result<()> {
        self.buf.clear();
        bincode::encode_into_std_write(value, &mut self.buf, config()).map_err(io::Error::other)?;
        let len = self.buf.len() as u32;
        self.out.write_all(&len.to_le_bytes())?;
        self.out.write_all(&crc32(&self.buf).to_le_bytes())?;
        self.out.write_all(&self.buf)?;
        self.frames += 1;
        self.bytes += 8 + self.buf.len() as u64;
        Ok(())
    }

    pub fn write(&mut self, frame: &Frame) -> io::Result<()> {
        self.record(frame)
    }

    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }
}

/// Reads a recording record by record (memory: one record).
#[derive(Debug)]
pub struct Reader {
    input: BufReader<File>,
    path: PathBuf,
    record: u64,
    offset: u64,
    left: u64,
    buf: Vec<u8>,
}

impl Reader {
    /// Opens `path`, checks the magic and reads the header.
    pub fn open(path: &Path) -> Result<(Reader, Header), RecordError> {
        let io = |err| RecordError::Io {
            path: path.to_path_buf(),
            err,
        };
        let file = File::open(path).map_err(io)?;
        let len = file.metadata().map_err(io)?.len();
        let mut r = Reader {
            input: BufReader::with_capacity(256 * 1024, file),
            path: path.to_path_buf(),
            record: 0,
            offset: 0,
            left: len,
            buf: Vec::new(),
        };
        let mut magic = [0u8; 8];
        if len < 8 {
            return Err(RecordError::NotARecording(path.to_path_buf()));
        }
        r.input.read_exact(&mut magic).map_err(io)?;
        if &magic != MAGIC {
            return Err(RecordError::NotARecording(path.to_path_buf()));
        }
        r.offset = 8;
        r.left -= 8;
        let header: Header = match r.next_record()? {
            Some(h) => h,
            None => {
                return Err(RecordError::Truncated {
                    record: 0,
                    offset: 8,
                    wanted: 8,
                    have: 0,
                })
            }
        };
        if header.version != VERSION {
            return Err(RecordError::Version(header.version));
        }
        Ok((r, header))
    }

    /// Index of the next record (the header is record 0).
    pub fn position(&self) -> (u64, u64) {
        (self.record, self.offset)
    }

    fn take(&mut self, n: u64, wanted: u64) -> Result<(), RecordError> {
        if self.left < n {
            return Err(RecordError::Truncated {
                record: self.record,
                offset: self.offset,
                wanted,
                have: self.left,
            });
        }
        self.left -= n;
        Ok(())
    }

    fn next_record<T: Decode<()>>(&mut self) -> Result<Option<T>, RecordError> {
        if self.left == 0 {
            return Ok(None);
        }
        self.take(8, 8)?;
        let mut head = [0u8; 8];
        self.input
            .read_exact(&mut head)
            .map_err(|err| RecordError::Io {
                path: self.path.clone(),
                err,
            })?;
        let len = u32::from_le_bytes(head[..4].try_into().expect("4 bytes")) as usize;
        let crc = u32::from_le_bytes(head[4..].try_into().expect("4 bytes"));
        let (record, offset) = (self.record, self.offset);
        let corrupt = |why: String| RecordError::Corrupt {
            record,
            offset,
            why,
        };
        if len > MAX_RECORD {
            return Err(corrupt(format!(
                "record length {len} is beyond any record's ({MAX_RECORD})"
            )));
        }
        if self.left < len as u64 {
            return Err(RecordError::Truncated {
                record,
                offset,
                wanted: 8 + len as u64,
                have: 8 + self.left,
            });
        }
        self.left -= len as u64;
        self.buf.resize(len, 0);
        self.input
            .read_exact(&mut self.buf)
            .map_err(|err| RecordError::Io {
                path: self.path.clone(),
                err,
            })?;
        if crc32(&self.buf) != crc {
            return Err(corrupt("checksum mismatch".into()));
        }
        let (value, used) = bincode::decode_from_slice::<T, _>(&self.buf, config())
            .map_err(|e| corrupt(format!("cannot decode: {e}")))?;
        if used != len {
            return Err(corrupt(format!(
                "{} stray bytes after the record",
                len - used
            )));
        }
        self.record += 1;
        self.offset += 8 + len as u64;
        Ok(Some(value))
    }

    /// The next frame; `Ok(None)` at a clean end of file.
    pub fn next_frame(&mut self) -> Result<Option<Frame>, RecordError> {
        self.next_record()
    }
}

// ---- bincode encodings of the bus messages ----

/// Field-by-field encoding of a message with no arrays.
macro_rules! wire {
    ($t:ty { $($f:ident),* }) => {
        impl Encode for $t {
            fn encode<E: Encoder>(&self, e: &mut E) -> Result<(), EncodeError> {
                $( self.$f.encode(e)?; )*
                Ok(())
            }
        }
        impl<C> Decode<C> for $t {
            fn decode<D: Decoder<Context = C>>(d: &mut D) -> Result<Self, DecodeError> {
                Ok(Self { $( $f: Decode::decode(d)?, )* })
            }
        }
        bincode::impl_borrow_decode!($t);
    };
}

wire!(Report {
    tick,
    vehicle,
    flags,
    x,
    y,
    theta,
    measurement
});
wire!(Command {
    tick,
    vehicle,
    _pad,
    sent_ns,
    v,
    omega
});
wire!(FaultSignal { tick, index, _pad });
wire!(VehicleTruth {
    x,
    y,
    theta,
    value,
    flags,
    _pad,
    v,
    omega
});
wire!(SetpointEntry { kind, _pad, a, b });

fn count<E: Encoder>(n: u32, max: usize, e: &mut E) -> Result<usize, EncodeError> {
    n.encode(e)?;
    Ok((n as usize).min(max))
}

fn read_count<C, D: Decoder<Context = C>>(
    d: &mut D,
    max: usize,
    what: &'static str,
) -> Result<u32, DecodeError> {
    let n = u32::decode(d)?;
    if n as usize > max {
        return Err(DecodeError::OtherString(format!(
            "{what} = {n} is beyond {max}"
        )));
    }
    Ok(n)
}

impl Encode for TruthFrame {
    fn encode<E: Encoder>(&self, e: &mut E) -> Result<(), EncodeError> {
        self.tick.encode(e)?;
        self.sent_ns.encode(e)?;
        self.flags.encode(e)?;
        let n = count(self.n, MAX_VEHICLES, e)?;
        self.vehicles[..n].iter().try_for_each(|v| v.encode(e))
    }
}

impl<C> Decode<C> for TruthFrame {
    fn decode<D: Decoder<Context = C>>(d: &mut D) -> Result<Self, DecodeError> {
        let tick = u64::decode(d)?;
        let sent_ns = u64::decode(d)?;
        let flags = u32::decode(d)?;
        let n = read_count(d, MAX_VEHICLES, "truth n")?;
        let mut f = TruthFrame::new(tick, n as usize);
        f.sent_ns = sent_ns;
        f.flags = flags;
        for v in &mut f.vehicles[..n as usize] {
            *v = Decode::decode(d)?;
        }
        Ok(f)
    }
}
bincode::impl_borrow_decode!(TruthFrame);

impl Encode for SetpointFrame {
    fn encode<E: Encoder>(&self, e: &mut E) -> Result<(), EncodeError> {
        self.tick.encode(e)?;
        self.phase.encode(e)?;
        let n = count(self.n, MAX_VEHICLES, e)?;
        self.entries[..n].iter().try_for_each(|v| v.encode(e))
    }
}

impl<C> Decode<C> for SetpointFrame {
    fn decode<D: Decoder<Context = C>>(d: &mut D) -> Result<Self, DecodeError> {
        let tick = u64::decode(d)?;
        let phase = u32::decode(d)?;
        let n = read_count(d, MAX_VEHICLES, "setpoint n")?;
        let mut f = SetpointFrame::new(tick, phase, n as usize);
        for v in &mut f.entries[..n as usize] {
            *v = Decode::decode(d)?;
        }
        Ok(f)
    }
}
bincode::impl_borrow_decode!(SetpointFrame);

impl Encode for StatusMsg {
    fn encode<E: Encoder>(&self, e: &mut E) -> Result<(), EncodeError> {
        self.tick.encode(e)?;
        self.phase.encode(e)?;
        self.flags.encode(e)?;
        self.pieces.encode(e)?;
        self.n_joining.encode(e)?;
        self.inputs.encode(e)?;
        let n = count(self.n_active, MAX_VEHICLES, e)?;
        self.active[..n].iter().try_for_each(|v| v.encode(e))?;
        self.centroid.encode(e)?;
        self.desired.encode(e)?;
        self.radius_error.encode(e)?;
        self.angle_error.encode(e)?;
        self.field_at_centre.encode(e)?;
        self.radius.encode(e)?;
        let n = count(self.curve_len, MAX_CURVE, e)?;
        self.curve[..n].iter().try_for_each(|v| v.encode(e))
    }
}

impl<C> Decode<C> for StatusMsg {
    fn decode<D: Decoder<Context = C>>(d: &mut D) -> Result<Self, DecodeError> {
        let mut m = StatusMsg::empty();
        m.tick = Decode::decode(d)?;
        m.phase = Decode::decode(d)?;
        m.flags = Decode::decode(d)?;
        m.pieces = Decode::decode(d)?;
        m.n_joining = Decode::decode(d)?;
        m.inputs = Decode::decode(d)?;
        m.n_active = read_count(d, MAX_VEHICLES, "status n_active")?;
        for v in &mut m.active[..m.n_active as usize] {
            *v = Decode::decode(d)?;
        }
        m.centroid = Decode::decode(d)?;
        m.desired = Decode::decode(d)?;
        m.radius_error = Decode::decode(d)?;
        m.angle_error = Decode::decode(d)?;
        m.field_at_centre = Decode::decode(d)?;
        m.radius = Decode::decode(d)?;
        m.curve_len = read_count(d, MAX_CURVE, "status curve_len")?;
        for v in &mut m.curve[..m.curve_len as usize] {
            *v = Decode::decode(d)?;
        }
        Ok(m)
    }
}
bincode::impl_borrow_decode!(StatusMsg);

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_frames() -> Vec<Frame> {
        let mut truth = TruthFrame::new(7, 5);
        truth.vehicles[2].x = 1.5;
        truth.vehicles[4].flags = VehicleTruth::ALIVE;
        let mut sp = SetpointFrame::new(7, 2, 5);
        sp.entries[1].kind = 2;
        sp.entries[1].a = [3.0, -4.0];
        let mut st = StatusMsg::empty();
        st.tick = 7;
        st.phase = 2;
        st.n_active = 2;
        st.active[..2].copy_from_slice(&[3, 1]);
        st.curve_len = 3;
        st.curve[2] = [9.0, f64::MIN_POSITIVE];
        st.radius = 100.0;
        let report = Report {
            tick: 7,
            vehicle: 3,
            flags: 1,
            x: -2.0,
            y: 1e300,
            theta: 0.25,
            measurement: f64::NAN,
        };
        [
            Payload::Truth(truth),
            Payload::Setpoint(sp),
            Payload::Status(st),
            Payload::Report(report),
            Payload::Fault(FaultSignal {
                tick: 9,
                index: 1,
                _pad: 0,
            }),
        ]
        .into_iter()
        .enumerate()
        .map(|(k, payload)| Frame {
            tick: 7,
            recv_ns: 1000 + k as u64,
            sender: u128::MAX - k as u128,
            accepted: k % 2 == 0,
            payload,
        })
        .collect()
    }

    fn header() -> Header {
        Header {
            version: VERSION,
            mode: "lockstep".into(),
            speed: 1.0,
            fleet: "t".into(),
            scenario_toml: "name = \"x\"\n".into(),
        }
    }

    fn write(path: &Path, frames: &[Frame]) {
        let mut w = Writer::create(path, &header()).unwrap();
        for f in frames {
            w.write(f).unwrap();
        }
        w.flush().unwrap();
    }

    fn bits(f: &Frame) -> String {
        // NaN != NaN: compare the debug form, which prints NaN as NaN.
        format!("{f:?}")
    }

    #[test]
    fn crc_matches_the_standard_check_value() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    }

    #[test]
    fn frames_round_trip() {
        let dir = tempdir();
        let path = dir.join("bus.rec");
        let frames = sample_frames();
        write(&path, &frames);
        let (mut r, h) = Reader::open(&path).unwrap();
        assert_eq!(h, header());
        let mut back = Vec::new();
        while let Some(f) = r.next_frame().unwrap() {
            back.push(f);
        }
        assert_eq!(back.len(), frames.len());
        for (a, b) in frames.iter().zip(&back) {
            assert_eq!(bits(a), bits(b));
        }
    }

    #[test]
    fn every_cut_gives_whole_frames_then_a_truncation_error() {
        let dir = tempdir();
        let path = dir.join("bus.rec");
        let frames = sample_frames();
        write(&path, &frames);
        let full = std::fs::read(&path).unwrap();
        let cut_path = dir.join("cut.rec");
        for cut in 0..full.len() {
            std::fs::write(&cut_path, &full[..cut]).unwrap();
            let (mut r, _) = match Reader::open(&cut_path) {
                Ok(x) => x,
                Err(RecordError::NotARecording(_)) if cut < 8 => continue,
                Err(RecordError::Truncated { record: 0, .. }) => continue,
                Err(e) => panic!("cut {cut}: {e}"),
            };
            let mut whole = 0;
            loop {
                match r.next_frame() {
                    Ok(Some(_)) => whole += 1,
                    Ok(None) => break,
                    Err(RecordError::Truncated { record, .. }) => {
                        assert_eq!(record, whole + 1, "cut {cut}");
                        break;
                    }
                    Err(e) => panic!("cut {cut}: {e}"),
                }
            }
            assert!(whole <= frames.len() as u64);
        }
    }

    #[test]
    fn flipped_bytes_are_reported_as_corrupt() {
        let dir = tempdir();
        let path = dir.join("bus.rec");
        write(&path, &sample_frames());
        let mut bytes = std::fs::read(&path).unwrap();
        let at = bytes.len() - 20;
        bytes[at] ^= 0x40;
        std::fs::write(&path, &bytes).unwrap();
        let (mut r, _) = Reader::open(&path).unwrap();
        let err = loop {
            match r.next_frame() {
                Ok(Some(_)) => continue,
                Ok(None) => panic!("damage not seen"),
                Err(e) => break e,
            }
        };
        assert!(matches!(err, RecordError::Corrupt { .. }), "{err}");
        assert!(err.to_string().contains("checksum"), "{err}");
    }

    #[test]
    fn other_files_are_refused() {
        let dir = tempdir();
        let path = dir.join("x.rec");
        std::fs::write(&path, b"name = \"not a recording\"\n").unwrap();
        let e = Reader::open(&path).err().unwrap();
        assert!(e.to_string().contains("not a bus recording"), "{e}");
        std::fs::write(&path, [MAGIC.as_slice(), &[0xFF; 8]].concat()).unwrap();
        let e = Reader::open(&path).err().unwrap();
        assert!(matches!(e, RecordError::Corrupt { .. }), "{e}");
    }

    fn tempdir() -> PathBuf {
        let d = std::env::temp_dir().join(format!(
            "isofl-record-{}-{:?}",
            std::process::id(),
            std::thread::current().id()
        ));
        std::fs::create_dir_all(&d).unwrap();
        d
    }
}
