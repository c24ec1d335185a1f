//! A flight stepped from Python, one controller step at a time: the simulator flies in its own
//! thread as a software-in-the-loop autopilot ([`ofsim::sitl`]) whose pilot is the Python
//! caller. Each step hands out what the vehicle measured (the measurements the simulator's
//! own controller would get, after the scenario's faults and latencies, and the true state)
//! and takes the thrust and attitude setpoint to fly until the next step, through the
//! scenario's attitude loop (eq (23)). The Gymnasium environment `ofuav.gym` is built on it.
//!
//! The same scenario and seed give the same flight for the same commands, bit for bit: the
//! thread only waits for the commands, it draws nothing of its own.

use crate::controller::tuple3 as tuple3f;
use crate::flight::{stamped_json, Scenario};
use ofcore::controller::{FlowSample, Measurements};
use ofsim::provenance::Provenance;
use ofsim::scenario::CAPACITY;
use ofsim::sitl::{ExternalPilot, PilotCommand, PilotInput};
use ofsim::vehicle::V3;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::mpsc::{channel, Receiver, Sender};

/// Register the stepper in `m`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Stepper>()?;
    Ok(())
}

/// What the flight's thread reports.
enum Event {
    /// A controller step: its measurements and the true state; a command is awaited.
    Step(Box<PilotInput>),
    /// The flight ended: `summary.json`'s text (or why it could not be made).
    Done(Result<String, String>),
}

/// The pilot inside the simulator's thread: each step out, the command in. A caller gone (the
/// stepper dropped mid-flight) commands zero thrust, so that the flight ends at once on the
/// ground instead of flying on to its time limit.
struct ChannelPilot {
    events: Sender<Event>,
    commands: Receiver<PilotCommand>,
}

impl ExternalPilot for ChannelPilot {
    fn step(&mut self, input: &PilotInput) -> PilotCommand {
        let cut = PilotCommand {
            thrust_n: 0.0,
            attitude_sp_rad: V3::zeros(),
        };
        if self.events.send(Event::Step(Box::new(*input))).is_err() {
            return cut;
        }
        self.commands.recv().unwrap_or(cut)
    }

    fn wants_measurements(&self) -> bool {
        true
    }
}

/// Fly `sc` with `pilot` (vision in the loop when the scenario measures from frames), then
/// report the summary.
fn fly(sc: ofsim::scenario::Scenario, mut pilot: ChannelPilot) {
    let events = pilot.events.clone();
    let report = if sc.needs_vision() {
        layer(&sc).map(|mut layer| {
            let s = ofsim::sim::run_sitl(&sc, Some(&mut layer), &mut pilot);
            (s, ofloop::provenance(&sc, layer.estimator.as_ref()))
        })
    } else {
        Ok((
            ofsim::sim::run_sitl(&sc, None, &mut pilot),
            Provenance::of(&sc),
        ))
    };
    let json = report.and_then(|(summary, provenance)| stamped_json(&summary, &provenance));
    // The stepper may be gone: nobody is left to tell.
    let _ = events.send(Event::Done(json));
}

/// The scenario's vision layer, as `ofloop::fly` builds it.
fn layer(sc: &ofsim::scenario::Scenario) -> Result<ofvision::pipeline::InLoop, String> {
    let kind = ofloop::estimator_of(sc).map_err(|e| e.to_string())?;
    let mut layer =
        ofloop::InLoop::new(ofloop::build_estimator(sc, kind).map_err(|e| e.to_string())?)
            .with_pad_corner_window(ofloop::in_loop::pad_corner_window(sc));
    layer
        .estimator
        .set_lens(ofloop::in_loop::section_lens(&sc.camera));
    Ok(layer)
}

/// A flight stepped from Python. `Stepper(scenario)` starts it; [`Stepper::observe`] gives the
/// first step's measurements; [`Stepper::command`] flies a setpoint to the next step. The flight
/// ends at an exit (touchdown, collision, divergence) or the scenario's time limit: `observe`
/// and `command` then return None and `summary_json` holds the summary.
#[pyclass(module = "ofuav._ofuav", unsendable)]
pub struct Stepper {
    commands: Sender<PilotCommand>,
    /// None only while a step is awaited (the GIL released).
    events: Option<Receiver<Event>>,
    current: Option<Box<PilotInput>>,
    summary: Option<Result<String, String>>,
    started: bool,
    /// Eq (28)'s camera settings, for the observation's `w_star_ned_1_s`.
    affine: ofcore::affine_flow::AffineFlowParams,
}

impl Stepper {
    /// Wait (the GIL released) for the flight's next event.
    fn next(&mut self, py: Python<'_>) {
        if self.summary.is_some() {
            self.current = None;
            return;
        }
        let Some(events) = self.events.take() else {
            self.summary = Some(Err("the flight's events are gone".into()));
            return;
        };
        let (events, event) = py.detach(move || {
            let e = events.recv();
            (events, e)
        });
        self.events = Some(events);
        match event {
            Ok(Event::Step(input)) => self.current = Some(input),
            Ok(Event::Done(s)) => {
                self.current = None;
                self.summary = Some(s);
            }
            Err(_) => {
                self.current = None;
                self.summary = Some(Err("the flight's thread ended without a summary".into()));
            }
        }
    }
}

#[pymethods]
impl Stepper {
    #[new]
    fn new(scenario: &Scenario) -> PyResult<Self> {
        let (ev_tx, ev_rx) = channel();
        let (cmd_tx, cmd_rx) = channel();
        let sc = scenario.sc.clone();
        let affine = sc
            .controller_params()
            .map_err(|e| crate::errors::scenario(format!("{}: {e}", sc.name)))?
            .affine;
        let pilot = ChannelPilot {
            events: ev_tx,
            commands: cmd_rx,
        };
        std::thread::Builder::new()
            .name(format!("ofuav-stepper-{}", sc.name))
            .spawn(move || fly(sc, pilot))
            .map_err(|e| PyValueError::new_err(format!("cannot start the flight: {e}")))?;
        Ok(Self {
            commands: cmd_tx,
            events: Some(ev_rx),
            current: None,
            summary: None,
            started: false,
            affine,
        })
    }

    /// This step's measurements and true state (a dict), or None once the flight has ended.
    fn observe<'py>(&mut self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        if !self.started {
            self.started = true;
            self.next(py);
        }
        match self.current.as_deref() {
            Some(input) => observation(py, input, &self.affine).map(Some),
            None => Ok(None),
        }
    }

    /// Fly `thrust_n` (N) and the attitude setpoint `(phi, theta, psi)` (rad) to the next
    /// controller step; its observation, or None when the flight ended. Non-finite numbers
    /// are refused (ValueError): the vehicle is never commanded a NaN.
    fn command<'py>(
        &mut self,
        py: Python<'py>,
        thrust_n: f64,
        attitude_sp_rad: [f64; 3],
    ) -> PyResult<Option<Bound<'py, PyDict>>> {
        if !(thrust_n.is_finite() && attitude_sp_rad.iter().all(|x| x.is_finite())) {
            return Err(PyValueError::new_err(format!(
                "a command must be finite: thrust {thrust_n} N, attitude {attitude_sp_rad:?} rad"
            )));
        }
        self.observe(py)?;
        if self.current.is_none() {
            return Ok(None);
        }
        let cmd = PilotCommand {
            thrust_n,
            attitude_sp_rad: V3::from(attitude_sp_rad),
        };
        if self.commands.send(cmd).is_err() {
            self.summary = Some(Err("the flight's thread is gone".into()));
        }
        self.next(py);
        self.observe(py)
    }

    /// Whether the flight has ended.
    #[getter]
    fn done(&self) -> bool {
        self.summary.is_some()
    }

    /// `summary.json`'s text once the flight has ended (None before).
    #[getter]
    fn summary_json(&self) -> PyResult<Option<String>> {
        match &self.summary {
            None => Ok(None),
            Some(Ok(s)) => Ok(Some(s.clone())),
            Some(Err(e)) => Err(crate::errors::ScenarioError::new_err(e.clone())),
        }
    }
}

fn tuple3(v: &V3) -> (f64, f64, f64) {
    (v.x, v.y, v.z)
}

/// The observation of one step: `t_s`, the true `pos_ned_m` and `vel_ned_m_s`, the IMU and
/// the measurements, with ofcore's names (`update`'s keyword arguments).
fn observation<'py>(
    py: Python<'py>,
    input: &PilotInput,
    affine: &ofcore::affine_flow::AffineFlowParams,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("t_s", input.t_s)?;
    d.set_item("pos_ned_m", tuple3(&input.pos_ned_m))?;
    d.set_item("vel_ned_m_s", tuple3(&input.vel_ned_m_s))?;
    let m = input
        .measurements
        .unwrap_or_else(Measurements::<CAPACITY>::none);
    d.set_item("attitude_wxyz", m.attitude.map(|a| a.wxyz()))?;
    d.set_item("omega_body_rad_s", m.omega_body_rad_s.map(|w| tuple3f(&w)))?;
    d.set_item(
        "target_bearing_body",
        m.target_bearing_body.map(|p| tuple3f(&p)),
    )?;
    d.set_item("height_m", m.height_m)?;
    d.set_item("flow_age_s", m.flow_age_s)?;
    d.set_item("target_age_s", m.target_age_s)?;
    flow_items(py, &d, &m.flow)?;
    d.set_item("w_star_ned_1_s", w_star(&m, affine).map(|w| tuple3f(&w)))?;
    type Slot = Option<((f32, f32, f32), (f32, f32, f32))>;
    let obstacles: Vec<Slot> = m
        .obstacles
        .iter()
        .map(|o| o.map(|o| (tuple3f(&o.bearing_body), tuple3f(&o.w_ned_1_s))))
        .collect();
    d.set_item("obstacles", obstacles)?;
    Ok(d)
}

/// The flow sample as `update`'s arguments: `w_ned_1_s`, or `affine` `(A, b_px, frame_dt_s)`
/// with its `frame_imu`, and `flow_quality`.
fn flow_items(py: Python<'_>, d: &Bound<'_, PyDict>, flow: &FlowSample) -> PyResult<()> {
    d.set_item("w_ned_1_s", py.None())?;
    d.set_item("affine", py.None())?;
    d.set_item("frame_imu", py.None())?;
    d.set_item("flow_quality", 0u8)?;
    match flow {
        FlowSample::Missing => {}
        FlowSample::Ned { w_ned_1_s, quality } => {
            d.set_item("w_ned_1_s", tuple3f(w_ned_1_s))?;
            d.set_item("flow_quality", *quality)?;
        }
        FlowSample::Affine {
            displacement,
            frame_dt_s,
            quality,
            frame_imu,
        } => {
            let a = displacement.a;
            let rows = ((a[(0, 0)], a[(0, 1)]), (a[(1, 0)], a[(1, 1)]));
            let b = (displacement.b_px.x, displacement.b_px.y);
            d.set_item("affine", (rows, b, *frame_dt_s))?;
            d.set_item(
                "frame_imu",
                frame_imu.map(|f| (tuple3f(&f.omega_body_rad_s), f.attitude.wxyz())),
            )?;
            d.set_item("flow_quality", *quality)?;
        }
    }
    Ok(())
}

/// The flow of this step's sample as the law would take it before its filter: `w` itself, or
/// eq (28)'s `w*` from the affine displacement with the frame IMU (else this step's IMU).
fn w_star(
    m: &Measurements<CAPACITY>,
    affine: &ofcore::affine_flow::AffineFlowParams,
) -> Option<ofcore::Vec3> {
    match &m.flow {
        FlowSample::Missing => None,
        FlowSample::Ned { w_ned_1_s, .. } => Some(*w_ned_1_s),
        FlowSample::Affine {
            displacement,
            frame_dt_s,
            frame_imu,
            ..
        } => {
            let (omega, attitude) = match frame_imu {
                Some(f) => (f.omega_body_rad_s, f.attitude),
                None => (m.omega_body_rad_s?, m.attitude?),
            };
            ofcore::affine_flow::flow_from_affine(
                displacement,
                *frame_dt_s,
                &omega,
                &attitude,
                affine,
            )
            .ok()
        }
    }
}
