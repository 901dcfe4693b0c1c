//! The run options on the command line: `melarm transfer`, `teleop` and
//! `compare` take their flags from [`melarm_sim::RUN_OPTIONS`], the one
//! declaration, so a flag cannot be missing from one of them or spelt two
//! ways.

use clap::builder::PossibleValuesParser;
use clap::{Arg, ArgAction, ArgMatches, Args, Command, FromArgMatches};
use melarm_core::{Joints, Vec3};
use melarm_sim::ENGINES;
use melarm_sim::options::{OptionKind, RunOption, SLAVE_LAWS, for_config_field, surface};
use melarm_sim::{OptionValue, RUN_OPTIONS, RunOptions};

/// The run options a command offers (`S`, a [`surface`] bit), as clap
/// arguments.
#[derive(Debug, Clone, Default)]
pub(crate) struct RunOptionArgs<const S: u8> {
    /// The values given.
    pub options: RunOptions,
}

/// `melarm transfer`'s options.
pub(crate) type TransferOptions = RunOptionArgs<{ surface::TRANSFER }>;
/// `melarm teleop`'s options.
pub(crate) type TeleopOptions = RunOptionArgs<{ surface::TELEOP }>;
/// `melarm compare`'s options (the disturbances every law gets).
pub(crate) type CompareRunOptions = RunOptionArgs<{ surface::COMPARE }>;

fn offered(surface: u8) -> impl Iterator<Item = &'static RunOption> {
    RUN_OPTIONS.iter().filter(move |o| o.on(surface))
}

// The parsers of comma-separated numbers, shared by every command.

/// `n` comma-separated finite numbers.
fn parse_list(s: &str, n: usize) -> Result<Vec<f64>, String> {
    let v: Result<Vec<f64>, _> = s.split(',').map(|p| p.trim().parse::<f64>()).collect();
    let v = v.map_err(|e| format!("{s:?}: {e}"))?;
    if v.len() != n {
        return Err(format!(
            "expected {n} comma-separated numbers, got {}",
            v.len()
        ));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err("values must be finite".to_string());
    }
    Ok(v)
}

/// `X,Y,Z`.
pub(crate) fn parse_vec3(s: &str) -> Result<Vec3, String> {
    parse_list(s, 3).map(|v| Vec3::new(v[0], v[1], v[2]))
}

/// `T1,...,T7`.
pub(crate) fn parse_joints(s: &str) -> Result<Joints, String> {
    parse_list(s, 7).map(|v| Joints::from_column_slice(&v))
}

/// `T0,T1,FX,FY,FZ`: a push from T0 to T1 seconds (`0 <= T0 < T1`) of
/// the force (FX, FY, FZ) newtons.
pub(crate) fn parse_push(s: &str) -> Result<[f64; 5], String> {
    let v = parse_list(s, 5)?;
    if !(v[0] >= 0.0 && v[1] > v[0]) {
        return Err(format!(
            "{s:?}: a push is T0,T1,FX,FY,FZ with 0 <= T0 < T1 (seconds), got T0 {} and T1 {}",
            v[0], v[1]
        ));
    }
    Ok([v[0], v[1], v[2], v[3], v[4]])
}

/// The clap argument of an option.
fn arg_of(o: &RunOption) -> Arg {
    let unit = if o.unit.is_empty() {
        String::new()
    } else {
        format!(", {}", o.unit)
    };
    let help = format!(
        "{}{unit} [default: {}]",
        o.doc.trim_end_matches('.'),
        o.default
    );
    let arg = Arg::new(o.name).long(o.name.replace('_', "-")).help(help);
    match o.kind {
        OptionKind::Flag => arg.action(ArgAction::SetTrue),
        OptionKind::Law => arg.value_parser(PossibleValuesParser::new(SLAVE_LAWS.map(|(n, _)| n))),
        OptionKind::Engine => arg.value_parser(PossibleValuesParser::new(ENGINES.map(|(n, _)| n))),
        OptionKind::Point => arg
            .value_name("X,Y,Z")
            .allow_hyphen_values(true)
            .value_parser(parse_vec3),
        OptionKind::Number { .. } => arg
            .value_name(value_name(o.unit))
            .allow_negative_numbers(true)
            .value_parser(clap::value_parser!(f64)),
        OptionKind::Seed => arg.value_name("N").value_parser(clap::value_parser!(u64)),
        OptionKind::Push => arg
            .value_name("T0,T1,FX,FY,FZ")
            .allow_hyphen_values(true)
            .action(ArgAction::Append)
            .value_parser(parse_push),
    }
}

/// A value's placeholder from its unit (`M`, `NM`, `KG`, ...).
fn value_name(unit: &str) -> String {
    match unit {
        "" => "VALUE".to_string(),
        u => u.replace(' ', "").to_uppercase(),
    }
}

impl<const S: u8> Args for RunOptionArgs<S> {
    fn augment_args(cmd: Command) -> Command {
        offered(S).fold(cmd, |cmd, o| cmd.arg(arg_of(o)))
    }

    fn augment_args_for_update(cmd: Command) -> Command {
        Self::augment_args(cmd)
    }
}

impl<const S: u8> FromArgMatches for RunOptionArgs<S> {
    fn from_arg_matches(m: &ArgMatches) -> Result<Self, clap::Error> {
        let mut a = RunOptionArgs::default();
        a.update_from_arg_matches(m)?;
        Ok(a)
    }

    fn update_from_arg_matches(&mut self, m: &ArgMatches) -> Result<(), clap::Error> {
        for o in offered(S) {
            let value = match o.kind {
                OptionKind::Flag => m.get_flag(o.name).then_some(OptionValue::Flag(true)),
                OptionKind::Law | OptionKind::Engine => m
                    .get_one::<String>(o.name)
                    .map(|s| OptionValue::Text(s.clone())),
                OptionKind::Point => m
                    .get_one::<Vec3>(o.name)
                    .map(|p| OptionValue::Point([p.x, p.y, p.z])),
                OptionKind::Number { .. } => {
                    m.get_one::<f64>(o.name).map(|v| OptionValue::Number(*v))
                }
                OptionKind::Push => m
                    .get_many::<[f64; 5]>(o.name)
                    .map(|v| OptionValue::Pushes(v.copied().collect())),
                OptionKind::Seed => {
                    // Exact in u64, not through a float.
                    if let Some(s) = m.get_one::<u64>(o.name) {
                        self.options.seed = Some(*s);
                    }
                    None
                }
            };
            if let Some(v) = value {
                self.options
                    .set(o.name, &v)
                    .map_err(|e| clap::Error::raw(clap::error::ErrorKind::ValueValidation, e))?;
            }
        }
        Ok(())
    }
}

/// The option a person typed for a [`melarm_sim::TransferConfig`] field
/// that an option sets (the field's own path for the others).
pub(crate) fn flag_of_config_field(path: &str) -> String {
    if let Some(axis) = path.strip_prefix("goal.") {
        return format!("--goal (its {axis})");
    }
    for_config_field(path)
        .or_else(|| melarm_sim::options::find(path))
        .map_or_else(|| path.to_string(), RunOption::flag)
}
