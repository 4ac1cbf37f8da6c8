//! The file of a checkpoint batch (`checkpoints/b-NNNNNN.batch`): the `runs` and `estimates`
//! rows of a batch of finished units as fixed little-endian records, with a BLAKE3 hash of the
//! whole file (issue 18).
//!
//! A checkpoint is read back only by fogcal, on resume and to assemble the final tables, so it
//! need not be Parquet: encoding a batch in Parquet (frames, dictionaries, statistics, zstd)
//! cost as much CPU as simulating short units, on a core the simulation needed, and the final
//! tables then decoded it all again. A record is a copy of the row's fields; the final tables are
//! encoded in Parquet once, from these records (`crate::store::assemble`).
//!
//! # Layout (format 1)
//!
//! ```text
//! magic        "FOGCALB" + format byte 1
//! batch        its number u32 (the NNNNNN of its name: a file copied over another is seen)
//! names        Method, Solver, Quantity: u8 count, then each name as u8 length + UTF-8
//! records      one per unit, in plan order (grid point, seed):
//!                sigma_index u32, seed u32, sigma_rad_s f64, arw_rad_sqrt_s f64,
//!                axes: u16 count, each name (u16 length + UTF-8) and value (tag u8: 0 bool
//!                + u8, 1 number + f64, 2 text + u16 length + UTF-8),
//!                runs: u32 count, u32 bytes, rows; estimates: u32 count, rows
//! directory    per unit: sigma_index u32, seed u32, record offset u64, record length u32
//! trailer      units u32, directory offset u64, BLAKE3 of every byte before it (32 bytes),
//!              magic again
//! ```
//!
//! A `runs` row: pass u32, orientation u32, method u8 (an index into the file's names), a
//! presence mask u8 (bit k: the k-th `fit_rms_*` is there), the drifts (north, up, east, rad/s)
//! and `s_d` as f64, then the present `fit_rms_*` in the order of [`RunRow`]. An `estimates`
//! row: pass u32, method, solver and quantity u8, a mask u8 (bit 0 `rel_error`, bit 1
//! `filter_std`), truth, estimate and abs_error f64, then the present options. Floats are stored
//! by their bits, so a row reads back identical.
//!
//! The enums are stored by their index in the file's own list of names (the [`Named::NAMES`]
//! of the writer, aliases included), not by the variant's index in this build: a checkpoint written by another version of fogcal (a resume
//! after an upgrade) still reads, and a spelling this version does not know is an error. A
//! unit's rows share its grid point's columns (sigma, ARW, axes), stored once per record.

use std::ops::Range;
use std::path::{Path, PathBuf};

use crate::config::AxisValue;
use crate::model::calibration::Solver;
use crate::model::coefficients::Quantity;
use crate::model::experiment::UnitNoise;
use crate::model::names::Named;
use crate::model::spec::Method;
use crate::store::tables::{EstimateRow, RunRow};

/// The first (and last) bytes of a batch file: a name and the format's number.
const MAGIC: &[u8; 8] = b"FOGCALB\x01";

/// The trailer's length: units, directory offset, hash, magic.
const TRAILER: usize = 4 + 8 + 32 + MAGIC.len();

/// A unit's place in the tables: (grid point, seed).
pub type UnitId = (u32, u32);

/// A batch file that does not read back, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("`{}` does not read back: {reason}", path.display())]
pub struct BatchFileError {
    /// The file.
    pub path: PathBuf,
    /// What is wrong with it.
    pub reason: String,
}

/// A unit's rows that cannot be stored as one record.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct RecordError(String);

/// The rows of one unit, encoded as its record (see the module's documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct UnitRecord {
    id: UnitId,
    bytes: Vec<u8>,
}

impl UnitRecord {
    /// Encodes the rows of unit `u`. Every row must be of that unit and share its grid point's
    /// columns (as [`crate::store::records::rows`] makes them).
    pub fn new(
        u: &UnitNoise,
        runs: &[RunRow],
        estimates: &[EstimateRow],
    ) -> Result<Self, RecordError> {
        let shared = Shared::of(u, runs, estimates)?;
        let mut w = Vec::with_capacity(64 + 100 * runs.len() + 56 * estimates.len());
        put_u32(&mut w, shared.sigma_index);
        put_u32(&mut w, shared.seed);
        put_f64(&mut w, shared.sigma_rad_s);
        put_f64(&mut w, shared.arw_rad_sqrt_s);
        put_axes(&mut w, shared.axes)?;
        put_u32(&mut w, count(runs.len(), "runs rows")?);
        let bytes_at = w.len();
        put_u32(&mut w, 0);
        for r in runs {
            put_run(&mut w, r);
        }
        let runs_bytes = count(w.len() - bytes_at - 4, "bytes of runs rows")?;
        w[bytes_at..bytes_at + 4].copy_from_slice(&runs_bytes.to_le_bytes());
        put_u32(&mut w, count(estimates.len(), "estimates rows")?);
        for e in estimates {
            put_estimate(&mut w, e);
        }
        Ok(Self {
            id: (u.sigma_index, u.seed),
            bytes: w,
        })
    }

    /// The unit it holds.
    pub fn id(&self) -> UnitId {
        self.id
    }
}

/// The columns every row of a unit repeats.
struct Shared<'a> {
    sigma_index: u32,
    seed: u32,
    sigma_rad_s: f64,
    arw_rad_sqrt_s: f64,
    axes: &'a [(String, AxisValue)],
}

impl<'a> Shared<'a> {
    fn of(
        u: &UnitNoise,
        runs: &'a [RunRow],
        estimates: &'a [EstimateRow],
    ) -> Result<Self, RecordError> {
        let all = runs
            .iter()
            .map(|r| {
                (
                    r.sigma_index,
                    r.seed,
                    r.sigma_rad_s,
                    r.arw_rad_sqrt_s,
                    &r.axes[..],
                )
            })
            .chain(estimates.iter().map(|e| {
                (
                    e.sigma_index,
                    e.seed,
                    e.sigma_rad_s,
                    e.arw_rad_sqrt_s,
                    &e.axes[..],
                )
            }));
        let mut shared: Option<Shared<'a>> = None;
        for (sigma_index, seed, sigma, arw, axes) in all {
            if (sigma_index, seed) != (u.sigma_index, u.seed) {
                return Err(RecordError(format!(
                    "a row of unit (grid point {sigma_index}, seed {seed}) among those of (grid point {}, seed {})",
                    u.sigma_index, u.seed
                )));
            }
            match &shared {
                None => {
                    shared = Some(Shared {
                        sigma_index,
                        seed,
                        sigma_rad_s: sigma,
                        arw_rad_sqrt_s: arw,
                        axes,
                    })
                }
                Some(s) => {
                    let same = s.sigma_rad_s.to_bits() == sigma.to_bits()
                        && s.arw_rad_sqrt_s.to_bits() == arw.to_bits()
                        && s.axes == axes;
                    if !same {
                        return Err(RecordError(format!(
                            "the rows of unit (grid point {sigma_index}, seed {seed}) differ in their grid point's columns"
                        )));
                    }
                }
            }
        }
        Ok(shared.unwrap_or(Shared {
            sigma_index: u.sigma_index,
            seed: u.seed,
            sigma_rad_s: u.sigma_rad_s,
            arw_rad_sqrt_s: 0.0,
            axes: &[],
        }))
    }
}

fn count(n: usize, what: &str) -> Result<u32, RecordError> {
    u32::try_from(n).map_err(|_| RecordError(format!("{n} {what} in one unit")))
}

fn put_u32(w: &mut Vec<u8>, x: u32) {
    w.extend_from_slice(&x.to_le_bytes());
}

fn put_f64(w: &mut Vec<u8>, x: f64) {
    w.extend_from_slice(&x.to_bits().to_le_bytes());
}

fn put_str(w: &mut Vec<u8>, s: &str) -> Result<(), RecordError> {
    let n =
        u16::try_from(s.len()).map_err(|_| RecordError(format!("a name of {} bytes", s.len())))?;
    w.extend_from_slice(&n.to_le_bytes());
    w.extend_from_slice(s.as_bytes());
    Ok(())
}

fn put_axes(w: &mut Vec<u8>, axes: &[(String, AxisValue)]) -> Result<(), RecordError> {
    let n =
        u16::try_from(axes.len()).map_err(|_| RecordError(format!("{} sweep axes", axes.len())))?;
    w.extend_from_slice(&n.to_le_bytes());
    for (name, value) in axes {
        put_str(w, name)?;
        match value {
            AxisValue::Bool(b) => w.extend_from_slice(&[0, u8::from(*b)]),
            AxisValue::Number(x) => {
                w.push(1);
                put_f64(w, *x);
            }
            AxisValue::Text(s) => {
                w.push(2);
                put_str(w, s)?;
            }
        }
    }
    Ok(())
}

/// The index of `v`'s spelling in the names of its type (the file's list is [`Named::NAMES`],
/// aliases included): the first entry of the variant, found by value, not by string.
fn code<T: Named>(v: T) -> u8 {
    u8::try_from(v.name_index()).expect("fewer than 256 names")
}

/// The options of a row as a presence mask and their values, in order.
fn options<const N: usize>(values: [Option<f64>; N]) -> (u8, impl Iterator<Item = f64>) {
    let mask = values
        .iter()
        .enumerate()
        .filter(|(_, v)| v.is_some())
        .fold(0u8, |m, (k, _)| m | (1 << k));
    (mask, values.into_iter().flatten())
}

fn run_options(r: &RunRow) -> [Option<f64>; 7] {
    [
        r.fit_rms_dv_e_m_s,
        r.fit_rms_att_n_rad,
        r.fit_rms_dv_n_m_s,
        r.fit_rms_att_e_rad,
        r.fit_rms_dr_n_m,
        r.fit_rms_dr_e_m,
        r.fit_rms_att_up_rad,
    ]
}

fn put_run(w: &mut Vec<u8>, r: &RunRow) {
    put_u32(w, r.pass);
    put_u32(w, r.orientation);
    let (mask, present) = options(run_options(r));
    w.extend_from_slice(&[code(r.method), mask]);
    for x in [r.drift_n_rad_s, r.drift_up_rad_s, r.drift_e_rad_s, r.s_d] {
        put_f64(w, x);
    }
    present.for_each(|x| put_f64(w, x));
}

fn put_estimate(w: &mut Vec<u8>, e: &EstimateRow) {
    put_u32(w, e.pass);
    let (mask, present) = options([e.rel_error, e.filter_std]);
    w.extend_from_slice(&[code(e.method), code(e.solver), code(e.quantity), mask]);
    for x in [e.truth, e.estimate, e.abs_error] {
        put_f64(w, x);
    }
    present.for_each(|x| put_f64(w, x));
}

/// The bytes of batch file number `number` holding `records` (at least one, in plan order,
/// distinct units).
pub fn encode(number: u32, records: &[UnitRecord]) -> Vec<u8> {
    let body: usize = records.iter().map(|r| r.bytes.len()).sum();
    let mut w = Vec::with_capacity(256 + body + 20 * records.len() + TRAILER);
    w.extend_from_slice(MAGIC);
    put_u32(&mut w, number);
    put_names::<Method>(&mut w);
    put_names::<Solver>(&mut w);
    put_names::<Quantity>(&mut w);
    let mut directory = Vec::with_capacity(20 * records.len());
    for r in records {
        put_u32(&mut directory, r.id.0);
        put_u32(&mut directory, r.id.1);
        directory.extend_from_slice(&(w.len() as u64).to_le_bytes());
        put_u32(
            &mut directory,
            u32::try_from(r.bytes.len()).expect("a unit's record is below 4 GiB"),
        );
        w.extend_from_slice(&r.bytes);
    }
    let directory_at = w.len() as u64;
    w.extend_from_slice(&directory);
    put_u32(
        &mut w,
        u32::try_from(records.len()).expect("fewer than 2^32 units in a batch"),
    );
    w.extend_from_slice(&directory_at.to_le_bytes());
    let hash = blake3::hash(&w);
    w.extend_from_slice(hash.as_bytes());
    w.extend_from_slice(MAGIC);
    w
}

fn put_names<T: Named>(w: &mut Vec<u8>) {
    w.push(u8::try_from(T::NAMES.len()).expect("fewer than 256 names"));
    for (s, _) in T::NAMES {
        w.push(u8::try_from(s.len()).expect("a spelling is short"));
        w.extend_from_slice(s.as_bytes());
    }
}

/// A batch file read back: its bytes, checked whole (magic, hash, directory), and where each
/// unit's record is. Records are decoded on demand ([`BatchFile::unit`]).
#[derive(Debug)]
pub struct BatchFile {
    path: PathBuf,
    number: u32,
    bytes: Vec<u8>,
    methods: Vec<Method>,
    solvers: Vec<Solver>,
    quantities: Vec<Quantity>,
    units: Vec<(UnitId, Range<usize>)>,
}

impl BatchFile {
    /// Reads `path` and checks it: its magic, its length, its hash, its names and its
    /// directory (units in plan order, records within the file). Does not decode the records.
    pub fn read(path: &Path) -> Result<Self, BatchFileError> {
        let bytes = std::fs::read(path).map_err(|e| BatchFileError {
            path: path.to_path_buf(),
            reason: format!("cannot read it: {e}"),
        })?;
        Self::from_bytes(path, bytes)
    }

    /// [`Self::read`] on bytes already read (`path` names the file in errors).
    pub fn from_bytes(path: &Path, bytes: Vec<u8>) -> Result<Self, BatchFileError> {
        let fail = |reason: String| BatchFileError {
            path: path.to_path_buf(),
            reason,
        };
        if bytes.len() < MAGIC.len() + TRAILER || !bytes.starts_with(MAGIC) {
            return Err(fail(match bytes.get(..7) {
                Some(b"FOGCALB") if bytes.len() >= 8 => format!(
                    "it is of format {}, which this version of fogcal does not read",
                    bytes[7]
                ),
                _ => format!("not a fogcal checkpoint batch ({} bytes)", bytes.len()),
            }));
        }
        if !bytes.ends_with(MAGIC) {
            return Err(fail("it is truncated (no trailer)".into()));
        }
        let trailer = bytes.len() - TRAILER;
        let hashed = trailer + 12;
        let stored = &bytes[hashed..hashed + 32];
        if blake3::hash(&bytes[..hashed]).as_bytes() != stored {
            return Err(fail("its content does not match its hash".into()));
        }
        let mut t = Reader::new(&bytes[trailer..hashed]);
        let (n, directory_at) = (t.u32(), t.u64());
        let mut header = Reader::new(&bytes[MAGIC.len()..]);
        let number = header.u32();
        let methods = names::<Method>(&mut header).map_err(fail)?;
        let solvers = names::<Solver>(&mut header).map_err(fail)?;
        let quantities = names::<Quantity>(&mut header).map_err(fail)?;
        let first = MAGIC.len() + header.at;
        let directory_at = usize::try_from(directory_at).unwrap_or(usize::MAX);
        let directory_end = (n as usize)
            .checked_mul(20)
            .and_then(|len| directory_at.checked_add(len));
        if header.failed || directory_at < first || directory_end != Some(trailer) {
            return Err(fail("its directory is not where its trailer says".into()));
        }
        let mut d = Reader::new(&bytes[directory_at..trailer]);
        let mut units: Vec<(UnitId, Range<usize>)> = Vec::with_capacity(n as usize);
        let mut next = first;
        for _ in 0..n {
            let id = (d.u32(), d.u32());
            let (at, len) = (d.u64() as usize, d.u32() as usize);
            if at != next || at.saturating_add(len) > directory_at {
                return Err(fail(format!(
                    "the record of unit (grid point {}, seed {}) is out of place",
                    id.0, id.1
                )));
            }
            if let Some((last, _)) = units.last()
                && *last >= id
            {
                return Err(fail(format!(
                    "unit (grid point {}, seed {}) after (grid point {}, seed {}): not in plan order",
                    id.0, id.1, last.0, last.1
                )));
            }
            units.push((id, at..at + len));
            next = at + len;
        }
        if next != directory_at || units.is_empty() {
            return Err(fail("its records do not fill it".into()));
        }
        Ok(Self {
            path: path.to_path_buf(),
            number,
            bytes,
            methods,
            solvers,
            quantities,
            units,
        })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The batch's number, as written into it.
    pub fn number(&self) -> u32 {
        self.number
    }

    /// Its units, in plan order.
    pub fn units(&self) -> impl ExactSizeIterator<Item = UnitId> + '_ {
        self.units.iter().map(|(id, _)| *id)
    }

    /// The rows of its `i`-th unit: `runs` and `estimates`.
    pub fn unit(&self, i: usize) -> Result<(Vec<RunRow>, Vec<EstimateRow>), BatchFileError> {
        let (mut r, header) = self.open(i);
        let runs = self.runs(&mut r, &header);
        let estimates = self.estimates(&mut r, &header);
        self.checked(i, &r, (runs, estimates))
    }

    /// How many `runs` and `estimates` rows its `i`-th unit has (its record's counts, the rows
    /// not decoded).
    pub fn row_counts(&self, i: usize) -> Result<(usize, usize), BatchFileError> {
        let (mut r, _) = self.open(i);
        let runs = r.u32() as usize;
        let runs_bytes = r.u32() as usize;
        r.skip(runs_bytes);
        let estimates = r.u32() as usize;
        r.skip_to_end();
        self.checked(i, &r, (runs, estimates))
    }

    /// The `runs` rows of its `i`-th unit.
    pub fn unit_runs(&self, i: usize) -> Result<Vec<RunRow>, BatchFileError> {
        let (mut r, header) = self.open(i);
        let runs = self.runs(&mut r, &header);
        // The estimates are checked when they are read.
        r.skip_to_end();
        self.checked(i, &r, runs)
    }

    /// The `estimates` rows of its `i`-th unit.
    pub fn unit_estimates(&self, i: usize) -> Result<Vec<EstimateRow>, BatchFileError> {
        let (mut r, header) = self.open(i);
        let _runs = r.u32();
        let runs_bytes = r.u32() as usize;
        r.skip(runs_bytes);
        let estimates = self.estimates(&mut r, &header);
        self.checked(i, &r, estimates)
    }

    /// A reader of the record `i`, past its header (a header of another unit than the
    /// directory's sets `failed`).
    fn open(&self, i: usize) -> (Reader<'_>, Header) {
        let (id, range) = &self.units[i];
        let mut r = Reader::new(&self.bytes[range.clone()]);
        let header = self.header(&mut r);
        if header.id != *id {
            r.failed = true;
        }
        (r, header)
    }

    /// `rows` if the record `i` decoded exactly (every byte read, every code known), else the
    /// error.
    fn checked<T>(&self, i: usize, r: &Reader<'_>, rows: T) -> Result<T, BatchFileError> {
        if !r.failed && r.left() == 0 {
            return Ok(rows);
        }
        let (sigma_index, seed) = self.units[i].0;
        Err(BatchFileError {
            path: self.path.clone(),
            reason: format!(
                "the record of unit (grid point {sigma_index}, seed {seed}) does not decode"
            ),
        })
    }

    fn header(&self, r: &mut Reader<'_>) -> Header {
        Header {
            id: (r.u32(), r.u32()),
            sigma_rad_s: r.f64(),
            arw_rad_sqrt_s: r.f64(),
            axes: r.axes(),
        }
    }

    /// The `runs` rows (count, bytes, rows); a row that does not decode sets `r.failed`.
    fn runs(&self, r: &mut Reader<'_>, h: &Header) -> Vec<RunRow> {
        let n = r.u32() as usize;
        let bytes = r.u32() as usize;
        let end = r.at.saturating_add(bytes);
        // The smallest row is 42 bytes: a count beyond that is a damaged record.
        let mut rows = Vec::with_capacity(n.min(bytes / 42));
        for _ in 0..n {
            match self.run(r, h) {
                Some(row) if !r.failed && r.at <= end => rows.push(row),
                _ => {
                    r.failed = true;
                    break;
                }
            }
        }
        if r.at != end {
            r.failed = true;
        }
        rows
    }

    fn run(&self, r: &mut Reader<'_>, h: &Header) -> Option<RunRow> {
        let (pass, orientation) = (r.u32(), r.u32());
        let method = self.code(r, &self.methods);
        let mask = r.u8();
        let [drift_n, drift_up, drift_e, s_d] = [r.f64(), r.f64(), r.f64(), r.f64()];
        let mut fits = [None; 7];
        for (k, fit) in fits.iter_mut().enumerate() {
            if mask & (1 << k) != 0 {
                *fit = Some(r.f64());
            }
        }
        (mask >> 7 == 0).then_some(())?;
        Some(RunRow {
            sigma_index: h.id.0,
            sigma_rad_s: h.sigma_rad_s,
            arw_rad_sqrt_s: h.arw_rad_sqrt_s,
            seed: h.id.1,
            pass,
            orientation,
            method: method?,
            drift_n_rad_s: drift_n,
            drift_up_rad_s: drift_up,
            drift_e_rad_s: drift_e,
            s_d,
            fit_rms_dv_e_m_s: fits[0],
            fit_rms_att_n_rad: fits[1],
            fit_rms_dv_n_m_s: fits[2],
            fit_rms_att_e_rad: fits[3],
            fit_rms_dr_n_m: fits[4],
            fit_rms_dr_e_m: fits[5],
            fit_rms_att_up_rad: fits[6],
            axes: h.axes.clone(),
        })
    }

    /// The `estimates` rows (count, rows); a row that does not decode sets `r.failed`.
    fn estimates(&self, r: &mut Reader<'_>, h: &Header) -> Vec<EstimateRow> {
        let n = r.u32() as usize;
        // The smallest row is 32 bytes.
        let mut rows = Vec::with_capacity(n.min(r.left() / 32));
        for _ in 0..n {
            match self.estimate(r, h) {
                Some(row) if !r.failed => rows.push(row),
                _ => {
                    r.failed = true;
                    break;
                }
            }
        }
        rows
    }

    fn estimate(&self, r: &mut Reader<'_>, h: &Header) -> Option<EstimateRow> {
        let pass = r.u32();
        let method = self.code(r, &self.methods);
        let solver = self.code(r, &self.solvers);
        let quantity = self.code(r, &self.quantities);
        let mask = r.u8();
        let [truth, estimate, abs_error] = [r.f64(), r.f64(), r.f64()];
        let rel_error = (mask & 1 != 0).then(|| r.f64());
        let filter_std = (mask & 2 != 0).then(|| r.f64());
        (mask >> 2 == 0).then_some(())?;
        Some(EstimateRow {
            sigma_index: h.id.0,
            sigma_rad_s: h.sigma_rad_s,
            arw_rad_sqrt_s: h.arw_rad_sqrt_s,
            seed: h.id.1,
            pass,
            method: method?,
            solver: solver?,
            quantity: quantity?,
            truth,
            estimate,
            abs_error,
            rel_error,
            filter_std,
            axes: h.axes.clone(),
        })
    }

    fn code<T: Copy>(&self, r: &mut Reader<'_>, values: &[T]) -> Option<T> {
        values.get(usize::from(r.u8())).copied()
    }
}

/// What a record holds before its rows.
struct Header {
    id: UnitId,
    sigma_rad_s: f64,
    arw_rad_sqrt_s: f64,
    axes: Vec<(String, AxisValue)>,
}

/// The spellings of `T` a file lists, as values of this version (an unknown one is an error).
fn names<T: Named>(r: &mut Reader<'_>) -> Result<Vec<T>, String> {
    let n = r.u8();
    let mut out = Vec::with_capacity(usize::from(n));
    for _ in 0..n {
        let len = usize::from(r.u8());
        let text = r.take(len);
        if r.failed {
            return Err("its list of names is truncated".into());
        }
        let text = String::from_utf8_lossy(text);
        out.push(T::from_name(&text).ok_or_else(|| {
            format!(
                "it names {} `{text}`, which this version of fogcal does not know",
                T::WHAT
            )
        })?);
    }
    Ok(out)
}

/// Little-endian reads that never panic: past the end, a read gives zeros and sets `failed`.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
    failed: bool,
}

impl<'a> Reader<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Self {
            bytes,
            at: 0,
            failed: false,
        }
    }

    fn left(&self) -> usize {
        self.bytes.len().saturating_sub(self.at)
    }

    fn take(&mut self, n: usize) -> &'a [u8] {
        match self.bytes.get(self.at..self.at.saturating_add(n)) {
            Some(s) => {
                self.at += n;
                s
            }
            None => {
                self.failed = true;
                self.at = self.bytes.len();
                &[]
            }
        }
    }

    fn skip(&mut self, n: usize) {
        self.take(n);
    }

    fn skip_to_end(&mut self) {
        self.at = self.bytes.len();
    }

    fn array<const N: usize>(&mut self) -> [u8; N] {
        self.take(N).try_into().unwrap_or([0; N])
    }

    fn u8(&mut self) -> u8 {
        self.array::<1>()[0]
    }

    fn u16(&mut self) -> u16 {
        u16::from_le_bytes(self.array())
    }

    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.array())
    }

    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.array())
    }

    fn f64(&mut self) -> f64 {
        f64::from_bits(self.u64())
    }

    fn str(&mut self) -> String {
        let n = usize::from(self.u16());
        match std::str::from_utf8(self.take(n)) {
            Ok(s) => s.to_string(),
            Err(_) => {
                self.failed = true;
                String::new()
            }
        }
    }

    fn axes(&mut self) -> Vec<(String, AxisValue)> {
        let n = self.u16();
        let mut axes = Vec::with_capacity(usize::from(n).min(self.left()));
        for _ in 0..n {
            if self.failed {
                break;
            }
            let name = self.str();
            let value = match self.u8() {
                0 => match self.u8() {
                    0 => AxisValue::Bool(false),
                    1 => AxisValue::Bool(true),
                    _ => {
                        self.failed = true;
                        AxisValue::Bool(false)
                    }
                },
                1 => AxisValue::Number(self.f64()),
                2 => AxisValue::Text(self.str()),
                _ => {
                    self.failed = true;
                    AxisValue::Bool(false)
                }
            };
            axes.push((name, value));
        }
        axes
    }
}

#[cfg(test)]
mod tests;
