//! FMU states (fmi2GetFMUstate and the calls around it): the saved copy of everything that
//! evolves, and [`Snapshots`], the one owner of the copies an importer holds pointers to.

use fmi::{fmi2FMUstate, Status};
use fmu_core::sim::Simulation;

use super::Instance;
use crate::state::{FmiVersion, Interface, MachineState};

/// A saved FMU state (fmi2GetFMUstate), owned by the [`Snapshots`] of the instance that made it.
pub struct Snapshot {
    pub(crate) state: MachineState,
    pub(crate) time: f64,
    pub(crate) values: Vec<f64>,
    pub(crate) input_derivs: Vec<f64>,
    /// See [`Instance`]'s field of the same name.
    pub(crate) ramp_from: Option<f64>,
    pub(crate) start_time: f64,
    pub(crate) stop_time: Option<f64>,
    pub(crate) tolerance: Option<f64>,
    pub(crate) wants_terminate: bool,
    /// Whether `values` holds the calculated outputs of its state (false: compute them when
    /// read).
    pub(crate) outputs_valid: bool,
    pub(crate) sim: Box<dyn Simulation>,
}

/// The FMU states an instance made and has not freed. It owns each one in its own box, so that
/// the state's address, which is the `fmi2FMUstate` the importer holds, stays put while the list
/// changes; dropping it (with the instance) frees every state still owned. It is the only place
/// where a state becomes an `fmi2FMUstate` and back: a pointer from the importer is recognised by
/// comparing it with the addresses of the states owned here, never by dereferencing it, so a
/// null, freed, foreign or random pointer is refused unread.
#[derive(Default)]
pub struct Snapshots {
    owned: Vec<Box<Snapshot>>,
}

impl Snapshots {
    /// The pointer the importer holds for `s`.
    fn handle(s: &Snapshot) -> fmi2FMUstate {
        s as *const Snapshot as fmi2FMUstate
    }

    fn position(&self, p: fmi2FMUstate) -> Option<usize> {
        if p.is_null() {
            return None;
        }
        self.owned.iter().position(|s| Self::handle(s) == p)
    }

    /// Takes ownership of `s` and returns the pointer to give the importer.
    pub fn insert(&mut self, s: Snapshot) -> fmi2FMUstate {
        let b = Box::new(s);
        let p = Self::handle(&b);
        self.owned.push(b);
        p
    }

    /// The state `p` names, if it is one of these.
    pub fn get(&self, p: fmi2FMUstate) -> Option<&Snapshot> {
        self.position(p).map(|k| &*self.owned[k])
    }

    /// The state `p` names, if it is one of these, to update in place (its address is kept).
    pub fn get_mut(&mut self, p: fmi2FMUstate) -> Option<&mut Snapshot> {
        self.position(p).map(|k| &mut *self.owned[k])
    }

    /// Frees the state `p` names; false (and nothing freed) if it is not one of these.
    pub fn free(&mut self, p: fmi2FMUstate) -> bool {
        match self.position(p) {
            Some(k) => {
                self.owned.swap_remove(k);
                true
            }
            None => false,
        }
    }
}

impl Instance {
    /// A copy of everything that evolves.
    pub fn snapshot(&mut self) -> Snapshot {
        self.settle_outputs();
        Snapshot {
            state: self.state,
            time: self.time,
            values: self.values.clone(),
            input_derivs: self.input_derivs.clone(),
            ramp_from: self.ramp_from,
            start_time: self.start_time,
            stop_time: self.stop_time,
            tolerance: self.tolerance,
            wants_terminate: self.wants_terminate,
            outputs_valid: self.outputs_valid,
            sim: self.sim.clone_box(),
        }
    }

    /// Copies the current state into `dst`, reusing its buffers.
    fn snapshot_into(&mut self, dst: &mut Snapshot) {
        self.settle_outputs();
        dst.state = self.state;
        dst.time = self.time;
        dst.values.clone_from(&self.values);
        dst.input_derivs.clone_from(&self.input_derivs);
        dst.ramp_from = self.ramp_from;
        dst.start_time = self.start_time;
        dst.stop_time = self.stop_time;
        dst.tolerance = self.tolerance;
        dst.wants_terminate = self.wants_terminate;
        dst.outputs_valid = self.outputs_valid;
        dst.sim = self.sim.clone_box();
    }

    /// Restores a snapshot (fmi2SetFMUstate).
    fn restore(&mut self, s: &Snapshot) {
        self.state = match (s.state, self.interface, self.version) {
            // A state saved in the error state restores to one from which the importer can go
            // on: a failed step (FMI 3.0, which has no such state: Step Mode), or an event to
            // handle.
            (
                MachineState::Error | MachineState::StepFailed,
                Interface::CoSimulation,
                FmiVersion::V3,
            ) => MachineState::StepComplete,
            (MachineState::Error, Interface::CoSimulation, FmiVersion::V2) => {
                MachineState::StepFailed
            }
            (MachineState::Error, Interface::ModelExchange, _) => MachineState::EventMode,
            (st, _, _) => st,
        };
        self.time = s.time;
        self.values.clone_from(&s.values);
        self.input_derivs.clone_from(&s.input_derivs);
        self.input_derivs_set = true;
        self.ramp_from = s.ramp_from;
        self.start_time = s.start_time;
        self.stop_time = s.stop_time;
        self.tolerance = s.tolerance;
        self.wants_terminate = s.wants_terminate;
        self.sim = s.sim.clone_box();
        if self.interface == Interface::ModelExchange {
            // The evaluations are at the saved time (a deserialized model has none of its own).
            self.sim.set_time(self.time);
        }
        self.outputs_valid = s.outputs_valid
            && self.state != MachineState::Instantiated
            && self.state != MachineState::InitializationMode;
        self.outputs_after_step = false;
        self.last_step_status = if self.state == MachineState::StepFailed {
            Status::Discard
        } else {
            Status::Ok
        };
    }

    /// fmi2GetFMUstate with `*FMUstate == NULL`: a new state, owned by this instance, and the
    /// pointer to hand the importer.
    pub fn new_fmu_state(&mut self) -> fmi2FMUstate {
        let s = self.snapshot();
        self.snapshots.insert(s)
    }

    /// fmi2GetFMUstate with a state of this instance: overwrites it with the current state, in
    /// place. False, and nothing changed, if `p` is not one of this instance's states.
    pub fn update_fmu_state(&mut self, p: fmi2FMUstate) -> bool {
        // The list is taken out for the copy, which reads the rest of the instance; moving it
        // moves no state (each is boxed), so the importer's pointer stays valid.
        let mut owned = std::mem::take(&mut self.snapshots);
        let found = match owned.get_mut(p) {
            Some(dst) => {
                self.snapshot_into(dst);
                true
            }
            None => false,
        };
        self.snapshots = owned;
        found
    }

    /// fmi2SetFMUstate: restores the state `p` names. False, and nothing changed, if `p` is not
    /// one of this instance's states.
    pub fn restore_fmu_state(&mut self, p: fmi2FMUstate) -> bool {
        let owned = std::mem::take(&mut self.snapshots);
        let found = match owned.get(p) {
            Some(s) => {
                self.restore(s);
                true
            }
            None => false,
        };
        self.snapshots = owned;
        found
    }
}
