//! Which physics engine runs the transfer ([`EngineKind`]).

use serde::{Deserialize, Serialize};

/// The physics engine a transfer runs on. The controllers, the servo law,
/// the actuator lag and the sensor models are melarm's on every engine;
/// what differs is the physics under them (see [`crate::engine`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EngineKind {
    /// rapier3d (f64), built into this crate: the default.
    #[default]
    Rapier,
    /// MuJoCo, through its Python package: available where the Python
    /// bindings have registered it ([`crate::register_engine`]), i.e. in a
    /// Python session with `melarm[mujoco]` installed.
    Mujoco,
}

/// The engines by the names the options take.
pub const ENGINES: [(&str, EngineKind); 2] = [
    ("rapier", EngineKind::Rapier),
    ("mujoco", EngineKind::Mujoco),
];

impl EngineKind {
    /// The engine's name, as the options take it.
    pub fn name(self) -> &'static str {
        match self {
            EngineKind::Rapier => "rapier",
            EngineKind::Mujoco => "mujoco",
        }
    }
}
