//! Why a step was refused: one enum for every refusal of [`crate::batch::StepBatch`]'s checks
//! and of [`crate::session::Session::step`], and one mapping to a gRPC status (the pattern of
//! qdrant's `StorageError`): the session knows nothing of tonic, the service converts at the
//! boundary. Every message names the offending field and index; numbers from the request are
//! printed with [`crate::bounded_number`], so no status outgrows gRPC's metadata limit.

use crate::bounded_number;
use tonic::{Code, Status};

/// A refused step. Nothing of the session changed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SessionError {
    /// The session was closed while the request waited for it.
    #[error("session_id {id} was closed")]
    Closed {
        /// The session id, already bounded for printing.
        id: String,
    },
    /// A required array does not have one value per vehicle.
    #[error("{field} has {len} values but vehicle_ids has {n}: the arrays are parallel")]
    NotParallel {
        /// The array.
        field: &'static str,
        /// Its length.
        len: usize,
        /// The number of vehicles.
        n: usize,
    },
    /// An optional array is neither empty nor one value per vehicle.
    #[error("{field} has {len} values but vehicle_ids has {n}: give one per vehicle or none")]
    NotOnePerVehicle {
        /// The array.
        field: &'static str,
        /// Its length.
        len: usize,
        /// The number of vehicles.
        n: usize,
    },
    /// A value out of its range.
    #[error("{field}[{index}] = {}: must be {need}", bounded_number(*value))]
    BadValue {
        /// The array.
        field: &'static str,
        /// The vehicle's index in the request.
        index: usize,
        /// The value sent.
        value: f64,
        /// What it must be.
        need: &'static str,
    },
    /// A vehicle's emergency deceleration below its comfortable one.
    #[error(
        "emergency_decel_mps2[{index}] = {} is below decel_mps2[{index}] = {}",
        bounded_number(*emergency),
        bounded_number(*decel)
    )]
    EmergencyBelowDecel {
        /// The vehicle's index in the request.
        index: usize,
        /// `emergency_decel_mps2[index]`.
        emergency: f64,
        /// `decel_mps2[index]`.
        decel: f64,
    },
    /// A vehicle listed twice.
    #[error(
        "vehicle_ids[{index}] = {id} repeats vehicle_ids[{first}]: each vehicle at most once per step"
    )]
    RepeatedVehicle {
        /// The second occurrence.
        index: usize,
        /// The vehicle.
        id: u64,
        /// The first occurrence.
        first: usize,
    },
    /// A vehicle both ended and stepped.
    #[error("ended_ids[{index}] = {id} is also stepped as vehicle_ids[{stepped}]")]
    EndedAndStepped {
        /// Its index in `ended_ids`.
        index: usize,
        /// The vehicle.
        id: u64,
        /// Its index in `vehicle_ids`.
        stepped: usize,
    },
    /// More vehicles in one request than the session allows.
    #[error("vehicle_ids has {n} vehicles; this session allows at most {max}")]
    TooManyVehicles {
        /// Vehicles in the request.
        n: usize,
        /// The session's limit.
        max: usize,
    },
    /// The step would make the session hold more vehicles than it allows.
    #[error("this step would hold {after} vehicles ({new} new); this session allows at most {max}")]
    WouldHoldTooMany {
        /// Vehicles held after the step.
        after: usize,
        /// New vehicles in the request.
        new: usize,
        /// The session's limit.
        max: usize,
    },
    /// The last step's index again, with other inputs (not a retry).
    #[error(
        "step_index {step} was already applied with different inputs; the next step is {}",
        step.wrapping_add(1)
    )]
    ReplayDiffers {
        /// The index of the last applied step.
        step: u64,
    },
    /// Neither the next step nor a retry of the last.
    #[error(
        "step_index {got} is out of order: the next step is {} (or {last} to retry the last one)",
        last.wrapping_add(1)
    )]
    OutOfOrder {
        /// The index sent.
        got: u64,
        /// The index of the last applied step.
        last: u64,
    },
}

impl SessionError {
    /// The gRPC code a client should act on: a bad request is INVALID_ARGUMENT (fix it), a
    /// limit RESOURCE_EXHAUSTED, a wrong step index FAILED_PRECONDITION (resynchronise), a
    /// closed session NOT_FOUND (open a new one).
    pub fn code(&self) -> Code {
        match self {
            SessionError::Closed { .. } => Code::NotFound,
            SessionError::NotParallel { .. }
            | SessionError::NotOnePerVehicle { .. }
            | SessionError::BadValue { .. }
            | SessionError::EmergencyBelowDecel { .. }
            | SessionError::RepeatedVehicle { .. }
            | SessionError::EndedAndStepped { .. } => Code::InvalidArgument,
            SessionError::TooManyVehicles { .. } | SessionError::WouldHoldTooMany { .. } => {
                Code::ResourceExhausted
            }
            SessionError::ReplayDiffers { .. } | SessionError::OutOfOrder { .. } => {
                Code::FailedPrecondition
            }
        }
    }
}

impl From<SessionError> for Status {
    fn from(e: SessionError) -> Self {
        Status::new(e.code(), e.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_and_bounded_messages() {
        let e = SessionError::BadValue {
            field: "speed_mps",
            index: 3,
            value: -1e300,
            need: "finite and ≥ 0",
        };
        let s = Status::from(e);
        assert_eq!(s.code(), Code::InvalidArgument);
        assert_eq!(
            s.message(),
            "speed_mps[3] = -1.000000e300: must be finite and ≥ 0"
        );
        let s = Status::from(SessionError::OutOfOrder {
            got: 0,
            last: u64::MAX,
        });
        assert_eq!(s.code(), Code::FailedPrecondition);
        assert!(
            s.message().contains("the next step is 0"),
            "{}",
            s.message()
        );
        assert_eq!(
            Status::from(SessionError::TooManyVehicles { n: 5, max: 4 }).code(),
            Code::ResourceExhausted
        );
    }
}
