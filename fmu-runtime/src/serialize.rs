//! The serialized FMU state: versioned and length-checked, so that a truncated, corrupted or
//! foreign buffer is refused with a reason instead of being read.
//!
//! Layout (little endian):
//! ```text
//! magic "EXOSTATE" (8) | format version u32 | GUID length u32 | GUID bytes
//! | machine state u8 | flags u8 (bit0 stop time defined, bit1 tolerance defined, bit2 terminated,
//!   bit3 outputs computed, bit4 the last step's input ramp applies, bit5 made by a Model
//!   Exchange instance)
//! | time f64 | start time f64 | stop time f64 | tolerance f64 | start of the ramp's step f64
//! | n_values u32 | values f64 × n | input derivatives f64 × n
//! | n_model u32 | model words f64 × n_model | FNV-1a 64 checksum of everything before it (u64)
//! ```

use crate::instance::{Instance, Snapshot};
use crate::state::{Interface, MachineState};

const MAGIC: &[u8; 8] = b"EXOSTATE";
/// Version of the layout; bump it when the layout changes.
pub const FORMAT_VERSION: u32 = 2;

fn fnv1a(data: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in data {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The serialized bytes of `s`, made by `inst`.
pub fn to_bytes(inst: &Instance, s: &Snapshot) -> Vec<u8> {
    let mut model = Vec::new();
    s.sim.save_state(&mut model);
    let mut out = Vec::with_capacity(64 + inst.guid.len() + 8 * (2 * s.values.len() + model.len()));
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(inst.guid.len() as u32).to_le_bytes());
    out.extend_from_slice(inst.guid.as_bytes());
    out.push(s.state.code());
    let flags = (s.stop_time.is_some() as u8)
        | ((s.tolerance.is_some() as u8) << 1)
        | ((s.wants_terminate as u8) << 2)
        | ((s.outputs_valid as u8) << 3)
        | ((s.ramp_from.is_some() as u8) << 4)
        | (((inst.interface == Interface::ModelExchange) as u8) << 5);
    out.push(flags);
    for x in [
        s.time,
        s.start_time,
        s.stop_time.unwrap_or(0.0),
        s.tolerance.unwrap_or(0.0),
        s.ramp_from.unwrap_or(0.0),
    ] {
        out.extend_from_slice(&x.to_le_bytes());
    }
    out.extend_from_slice(&(s.values.len() as u32).to_le_bytes());
    for x in s.values.iter().chain(&s.input_derivs) {
        out.extend_from_slice(&x.to_le_bytes());
    }
    out.extend_from_slice(&(model.len() as u32).to_le_bytes());
    for x in &model {
        out.extend_from_slice(&x.to_le_bytes());
    }
    let sum = fnv1a(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    out
}

/// Size of [`to_bytes`].
pub fn size(inst: &Instance, s: &Snapshot) -> usize {
    to_bytes(inst, s).len()
}

struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], String> {
        if self.data.len() - self.pos < n {
            return Err(format!(
                "the buffer is truncated: {what} needs {n} bytes at offset {}, {} left",
                self.pos,
                self.data.len() - self.pos
            ));
        }
        let s = &self.data[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    fn u8(&mut self, what: &str) -> Result<u8, String> {
        Ok(self.take(1, what)?[0])
    }
    fn u32(&mut self, what: &str) -> Result<u32, String> {
        Ok(u32::from_le_bytes(
            self.take(4, what)?.try_into().expect("4 bytes"),
        ))
    }
    fn f64(&mut self, what: &str) -> Result<f64, String> {
        Ok(f64::from_le_bytes(
            self.take(8, what)?.try_into().expect("8 bytes"),
        ))
    }
}

/// Decodes a buffer written by [`to_bytes`] for this instance's model.
pub fn from_bytes(inst: &Instance, data: &[u8]) -> Result<Snapshot, String> {
    if data.len() < MAGIC.len() + 8 || &data[..8] != MAGIC {
        return Err("the buffer is not a serialized state of this FMU (bad magic)".into());
    }
    let (body, sum) = data.split_at(data.len() - 8);
    if fnv1a(body) != u64::from_le_bytes(sum.try_into().expect("8 bytes")) {
        return Err("the buffer is corrupted or truncated (checksum mismatch)".into());
    }
    let mut r = Reader { data: body, pos: 8 };
    let version = r.u32("format version")?;
    if version != FORMAT_VERSION {
        return Err(format!(
            "format version {version} is not supported (this FMU writes version {FORMAT_VERSION})"
        ));
    }
    let glen = r.u32("GUID length")? as usize;
    let guid = r.take(glen, "GUID")?;
    if guid != inst.guid.as_bytes() {
        return Err(format!(
            "the state belongs to another model (GUID {}), not {}",
            String::from_utf8_lossy(guid),
            inst.guid
        ));
    }
    let state =
        MachineState::from_code(r.u8("machine state")?).ok_or("unknown machine state code")?;
    let flags = r.u8("flags")?;
    if flags & !0b11_1111 != 0 {
        return Err(format!("unknown flags {flags:#x}"));
    }
    let made_by = if flags & 32 != 0 {
        Interface::ModelExchange
    } else {
        Interface::CoSimulation
    };
    if made_by != inst.interface {
        return Err(format!(
            "the state was made by a {} instance; this instance is {} (instantiate it with the same fmuType)",
            made_by.name(),
            inst.interface.name()
        ));
    }
    if !state.belongs_to(inst.interface) {
        return Err(format!(
            "machine state {} is not a {} state",
            state.name(),
            inst.interface.name()
        ));
    }
    let time = r.f64("time")?;
    let start_time = r.f64("start time")?;
    let stop = r.f64("stop time")?;
    let tol = r.f64("tolerance")?;
    let ramp_from = r.f64("start of the ramp's step")?;
    let n = r.u32("number of values")? as usize;
    if n != inst.values.len() {
        return Err(format!(
            "the state has {n} values, the model has {}",
            inst.values.len()
        ));
    }
    let mut values = Vec::with_capacity(n);
    for _ in 0..n {
        values.push(r.f64("values")?);
    }
    let mut input_derivs = Vec::with_capacity(n);
    for _ in 0..n {
        input_derivs.push(r.f64("input derivatives")?);
    }
    let nm = r.u32("number of model words")? as usize;
    if nm > (body.len() - r.pos) / 8 {
        return Err(format!(
            "the buffer is truncated: {nm} model words announced, {} bytes left",
            body.len() - r.pos
        ));
    }
    let mut words = Vec::with_capacity(nm);
    for _ in 0..nm {
        words.push(r.f64("model words")?);
    }
    if r.pos != body.len() {
        return Err(format!(
            "{} unexpected bytes after the state",
            body.len() - r.pos
        ));
    }
    if [time, start_time, stop, tol, ramp_from]
        .iter()
        .chain(&values)
        .chain(&input_derivs)
        .any(|x| !x.is_finite())
    {
        return Err("the state holds a non-finite number".into());
    }
    let mut sim = inst.new_simulation();
    // The parameters live in the values; an initialized state must have valid ones.
    if let Err(e) = sim.load_parameters(&values) {
        if !matches!(
            state,
            MachineState::Instantiated | MachineState::InitializationMode
        ) {
            return Err(format!("the parameters in the state are invalid: {e}"));
        }
    }
    sim.restore_state(&words)
        .map_err(|e| format!("the integrator state is invalid: {e}"))?;
    Ok(Snapshot {
        state,
        time,
        values,
        input_derivs,
        ramp_from: (flags & 16 != 0).then_some(ramp_from),
        start_time,
        stop_time: (flags & 1 != 0).then_some(stop),
        tolerance: (flags & 2 != 0).then_some(tol),
        wants_terminate: flags & 4 != 0,
        // Without bit 3 (or from an older writer) the outputs are computed from the restored
        // values at the first get that asks for one.
        outputs_valid: flags & 8 != 0,
        sim,
    })
}
