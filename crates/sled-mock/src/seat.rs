//! The seat and dummy on the sled: the project's simulator (`sled-model`'s
//! streaming API) with the mock rig's own, perturbed parameters, driven by
//! the sled's actual acceleration. Its outputs are what the DAQ channels
//! measure, so measured and simulated differ the way they do in a real test
//! (a seat is never exactly its preset).
//!
//! Sign convention (docs/architecture.md): the sled is thrust with
//! acceleration `a` in the thrust direction; that is the floor deceleration
//! the occupant feels, `pulse_g = a / g`.
//!
//! The model runs from the fire until the sled has been at rest for
//! [`SETTLE_S`]; before it the outputs are the seat at rest, after it they
//! hold their last values (the dummy has come to rest on the seat).

use sled_model::{
    DesignVariables, FloorInput, Method, Model, Readings, Sample, Scenario, SeatParams, Stream,
    StreamState,
};
use sled_units::constants::STANDARD_GRAVITY_MPS2 as G;

use crate::Error;

/// After the sled stops, the model runs this long more, s.
pub const SETTLE_S: f64 = 0.5;

/// Where the model is.
#[derive(Debug, Clone, PartialEq)]
pub enum SeatStatus {
    /// At rest, waiting for a fire.
    Resting,
    /// Integrating.
    Running,
    /// Stopped after the shot; outputs held.
    Settled,
    /// The model failed (e.g. the front legs collapsed); outputs held.
    Failed(String),
}

/// The outputs of one instant, with the design variables computed once.
#[derive(Debug, Clone, Copy, Default)]
pub struct Outputs {
    pub sample: Sample,
    pub design: DesignVariables,
}

impl Outputs {
    fn of(sample: Sample) -> Outputs {
        Outputs {
            design: sample.design(),
            sample,
        }
    }
}

/// The simulated seat and dummy.
#[derive(Debug, Clone)]
pub struct SeatSim {
    stream: Stream,
    state: Option<StreamState>,
    rest: Outputs,
    now: Outputs,
    pub status: SeatStatus,
}

impl SeatSim {
    pub fn new(
        params: SeatParams,
        scenario: Scenario,
        readings: Readings,
    ) -> Result<SeatSim, Error> {
        let model = Model::new(params, scenario)
            .map_err(Error::Model)?
            .with_friction_slip(readings.friction_slip)
            .with_cushion_angle(readings.cushion_angle);
        let stream = Stream::new(model, Method::predictor_corrector());
        // A step of zero length hands back the outputs of the state at rest.
        let mut st = stream.start(0.0, 0.0).map_err(Error::Model)?;
        let rest = Outputs::of(
            stream
                .step(
                    &mut st,
                    FloorInput {
                        t_s: 0.0,
                        pulse_g: 0.0,
                    },
                )
                .map_err(Error::Model)?,
        );
        Ok(SeatSim {
            stream,
            state: None,
            rest,
            now: rest,
            status: SeatStatus::Resting,
        })
    }

    /// Starts the model at rest at `t_s` (the fire).
    pub fn begin(&mut self, t_s: f64) -> Result<(), Error> {
        let st = self.stream.start(t_s, 0.0).map_err(Error::Model)?;
        self.state = Some(st);
        self.now = self.rest;
        self.status = SeatStatus::Running;
        Ok(())
    }

    /// Advances to `t_s` with the sled's acceleration `accel_mps2` there.
    pub fn step(&mut self, t_s: f64, accel_mps2: f64) {
        if self.status != SeatStatus::Running {
            return;
        }
        let Some(st) = self.state.as_mut() else {
            return;
        };
        match self.stream.step(
            st,
            FloorInput {
                t_s,
                pulse_g: accel_mps2 / G,
            },
        ) {
            Ok(s) => self.now = Outputs::of(s),
            Err(e) => self.status = SeatStatus::Failed(e.to_string()),
        }
    }

    /// Stops integrating; the outputs hold.
    pub fn settle(&mut self) {
        if self.status == SeatStatus::Running {
            self.status = SeatStatus::Settled;
            self.state = None;
        }
    }

    /// Back to the seat at rest (a new seat for the next shot).
    pub fn reset(&mut self) {
        self.state = None;
        self.now = self.rest;
        self.status = SeatStatus::Resting;
    }

    pub fn outputs(&self) -> &Outputs {
        &self.now
    }

    pub fn model(&self) -> &Model {
        self.stream.model()
    }
}
