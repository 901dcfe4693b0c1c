//! # melarm-urdf
//!
//! Loads a seven-joint spherical-revolute-spherical (S-R-S) arm, such as
//! the KUKA LBR iiwa, the DLR LWR or MELARM itself, from a URDF robot
//! description into a [`melarm_core::Arm`].
//!
//! ```no_run
//! use melarm_core::{Arm, Joints, fk};
//! use melarm_urdf::{FromUrdf, UrdfOptions};
//!
//! let opts = UrdfOptions {
//!     base: Some("lbr_iiwa_link_0".into()),
//!     tip: Some("lbr_iiwa_link_7".into()),
//!     ..UrdfOptions::default()
//! };
//! let arm = Arm::from_urdf("kuka_iiwa/model.urdf", &opts)?;
//! let pose = fk(&arm, &Joints::zeros())?;
//! println!("tool point {:?}", pose.hand);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## What is read
//! The chain of joints from the **base** link to the **tip** link
//! ([`UrdfOptions`]; by default the root link and the one leaf below it)
//! must hold exactly seven moving joints, each `revolute` or `continuous`,
//! and any number of `fixed` joints:
//!
//! - a fixed joint on the chain is folded into the next moving joint's
//!   origin (or, after the seventh, into the tool frame), so the tool frame
//!   is the tip link's frame;
//! - the body a joint moves is its child link and every link attached to it
//!   by fixed joints, recursively (off the chain too, but never past a
//!   moving joint): their masses add up and their centres of gravity
//!   (each link's `<inertial><origin xyz>`, in the link's frame) are
//!   averaged by mass into the joint's frame. The rotational inertias are
//!   not read: the statics need none;
//! - links attached through a moving joint that is not on the chain (a
//!   gripper's fingers, a second arm) are not part of the arm, nor is
//!   anything between the root and the base, nor the base's own inertial:
//!   they do not move with the seven joints;
//! - `revolute` joints give the arm its limits (`<limit lower upper>`);
//!   an arm whose seven joints are all `continuous` has none; a chain
//!   mixing the two is refused. Every moving joint needs a positive
//!   `<limit velocity>` (the arm's rates);
//! - URDF has no gravity: [`UrdfOptions::gravity`] acts along `-z` of the
//!   base link's frame.
//!
//! The chain then goes to [`melarm_core::Arm::from_chain`], which finds its
//! S-R-S form or refuses it; its errors name the URDF's joints here
//! ([`UrdfError::NotSrs`]). melarm's own export of an arm, from its
//! shoulder link to its hand link, comes back as exactly the arm exported.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use melarm_core::{Arm, ChainJoint, ChainSpec, Frame, STANDARD_GRAVITY, Short, Vec3};
use urdf_rs::{JointType, Robot};

/// Everything that can go wrong in loading an arm from URDF.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum UrdfError {
    /// The file could not be read.
    #[error("cannot read URDF file {}: {source}", .path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The text is not a URDF robot description (malformed XML, a missing
    /// required element or attribute, a number that does not parse, text
    /// that is not UTF-8).
    #[error("cannot parse URDF{}: {message}", .path.as_ref().map(|p| format!(" file {}", p.display())).unwrap_or_default())]
    Parse {
        /// The file, or `None` for a string.
        path: Option<PathBuf>,
        /// The parser's message.
        message: String,
    },
    /// Two links or two joints of the same name.
    #[error("the URDF has two {kind}s named {name:?}")]
    DuplicateName {
        /// `"link"` or `"joint"`.
        kind: &'static str,
        /// The name.
        name: String,
    },
    /// A joint names a link that the URDF does not declare.
    #[error("joint {joint:?} names link {link:?}, which the URDF does not declare")]
    UndeclaredLink {
        /// The joint.
        joint: String,
        /// The link it names.
        link: String,
    },
    /// A link is the child of two joints (URDF is a tree).
    #[error("link {link:?} is the child of two joints, {:?} and {:?} (a URDF is a tree)", .joints[0], .joints[1])]
    TwoParents {
        /// The link.
        link: String,
        /// The two joints.
        joints: [String; 2],
    },
    /// No base was given and the URDF has no single root link (a link
    /// that is no joint's child).
    #[error("the URDF has {} root links ({}): name the base link", .roots.len(), .roots.join(", "))]
    Roots {
        /// The root links (none for a cycle).
        roots: Vec<String>,
    },
    /// The base or tip link named in [`UrdfOptions`] is not in the URDF.
    #[error("the URDF has no link named {name:?} (the {role}); its links are: {}", .links.join(", "))]
    MissingLink {
        /// `"base"` or `"tip"`.
        role: &'static str,
        /// The name given.
        name: String,
        /// Every link of the URDF, in file order.
        links: Vec<String>,
    },
    /// No tip was given and the tree below the base ends in more than one
    /// leaf link.
    #[error("the tree below {base:?} ends in {} leaf links ({}): name the tip link", .leaves.len(), .leaves.join(", "))]
    SeveralLeaves {
        /// The base link.
        base: String,
        /// The leaves, in file order.
        leaves: Vec<String>,
    },
    /// The tip is not below the base in the tree.
    #[error("no chain of joints leads from the base link {base:?} down to the tip link {tip:?}")]
    NoChain {
        /// The base link.
        base: String,
        /// The tip link.
        tip: String,
    },
    /// The chain from the base to the tip does not have exactly seven
    /// moving joints.
    #[error("the chain from {base:?} to {tip:?} has {} moving joints ({}); an S-R-S arm has 7", .joints.len(), .joints.join(", "))]
    JointCount {
        /// The base link.
        base: String,
        /// The tip link.
        tip: String,
        /// The moving joints on the chain, from the base.
        joints: Vec<String>,
    },
    /// A joint on the chain is neither revolute, continuous nor fixed (or
    /// is a revolute joint that mimics another).
    #[error(
        "joint {joint:?} on the chain is {kind}: only revolute, continuous and fixed joints are supported"
    )]
    UnsupportedJoint {
        /// The joint.
        joint: String,
        /// Its type, e.g. `"prismatic"`, or `"a mimic joint"`.
        kind: String,
    },
    /// The chain mixes revolute (limited) and continuous joints: the arm
    /// has limits on all seven joints or on none.
    #[error("the chain mixes revolute joints ({}) and continuous joints ({}): an arm has limits on all seven joints or on none", .revolute.join(", "), .continuous.join(", "))]
    MixedLimits {
        /// The revolute joints.
        revolute: Vec<String>,
        /// The continuous joints.
        continuous: Vec<String>,
    },
    /// A moving joint on the chain has no positive velocity limit.
    #[error("joint {joint:?} has velocity limit {} rad/s: every moving joint needs a finite positive <limit velocity=...>", Short(*.value))]
    Velocity {
        /// The joint.
        joint: String,
        /// Its velocity limit (0 when `<limit>` is absent).
        value: f64,
    },
    /// A link's inertial is out of its domain.
    #[error("link {link:?}: inertial {what} = {}: {reason}", Short(*.value))]
    Inertial {
        /// The link.
        link: String,
        /// `"mass"` or `"origin"`.
        what: &'static str,
        /// The offending value.
        value: f64,
        /// What it must satisfy.
        reason: &'static str,
    },
    /// The chain is not a spherical-revolute-spherical arm
    /// ([`melarm_core::Error::NotSrs`], with the joints' URDF names).
    #[error("not a spherical-revolute-spherical arm: joints {} and {}: {what}: {} (tolerance {} of the reach)", .joints[0], .joints[1], Short(*.value), Short(*.tolerance))]
    NotSrs {
        /// The two joints whose axes miss the form.
        joints: [String; 2],
        /// What they miss, with the unit of `value`.
        what: &'static str,
        /// By how much: a cosine, or metres.
        value: f64,
        /// The tolerance, as a fraction of the arm's reach for distances.
        tolerance: f64,
    },
    /// Any other refusal of [`melarm_core::Arm::from_chain`], with the
    /// joint it concerns when it concerns one.
    #[error("{}{source}", .joint.as_ref().map(|j| format!("joint {j:?}: ")).unwrap_or_default())]
    Core {
        /// The joint's URDF name, when the error names one.
        joint: Option<String>,
        /// The core's error.
        #[source]
        source: melarm_core::Error,
    },
}

/// Which part of a URDF is the arm, and the gravity it works in.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfOptions {
    /// The base link: the frame of every result. `None`: the root link.
    pub base: Option<String>,
    /// The tip link: the tool frame. `None`: the one leaf link below the
    /// base (an error if there are several).
    pub tip: Option<String>,
    /// Magnitude of gravity along `-z` of the base frame, m/s^2.
    pub gravity: f64,
}

impl Default for UrdfOptions {
    fn default() -> Self {
        UrdfOptions {
            base: None,
            tip: None,
            gravity: STANDARD_GRAVITY,
        }
    }
}

/// Loading an arm from a URDF file.
pub trait FromUrdf: Sized {
    /// The arm described by the URDF file at `path` (see the crate docs
    /// for what is read).
    ///
    /// # Errors
    /// [`UrdfError::Read`] for a file that cannot be read, and every error
    /// of [`chain_from_urdf_str`] and [`arm_from_urdf_str`].
    fn from_urdf<P: AsRef<Path>>(path: P, opts: &UrdfOptions) -> Result<Self, UrdfError>;
}

impl FromUrdf for Arm {
    fn from_urdf<P: AsRef<Path>>(path: P, opts: &UrdfOptions) -> Result<Arm, UrdfError> {
        arm_from_urdf(path, opts)
    }
}

/// The arm described by the URDF file at `path`.
///
/// # Errors
/// [`UrdfError::Read`] for a file that cannot be read, and every error of
/// [`arm_from_urdf_str`] (a [`UrdfError::Parse`] names the file).
pub fn arm_from_urdf<P: AsRef<Path>>(path: P, opts: &UrdfOptions) -> Result<Arm, UrdfError> {
    Ok(load_urdf(path, opts)?.arm)
}

/// The arm described by the URDF text `xml`.
///
/// # Errors
/// Every error of [`chain_from_urdf_str`], and [`UrdfError::NotSrs`] or
/// [`UrdfError::Core`] when [`melarm_core::Arm::from_chain`] refuses the
/// chain.
pub fn arm_from_urdf_str(xml: &str, opts: &UrdfOptions) -> Result<Arm, UrdfError> {
    Ok(load_urdf_str(xml, opts)?.arm)
}

/// The seven-joint chain that the URDF text `xml` describes between the
/// base and the tip of `opts`, as [`melarm_core::Arm::from_chain`] takes
/// it (not yet checked to be S-R-S).
///
/// # Errors
/// [`UrdfError::Parse`] for text that is not a URDF;
/// [`UrdfError::DuplicateName`], [`UrdfError::UndeclaredLink`] or
/// [`UrdfError::TwoParents`] for a URDF that is not one tree of uniquely
/// named parts; [`UrdfError::Roots`], [`UrdfError::MissingLink`],
/// [`UrdfError::SeveralLeaves`] or [`UrdfError::NoChain`] when the base
/// or the tip cannot be found; [`UrdfError::JointCount`],
/// [`UrdfError::UnsupportedJoint`], [`UrdfError::MixedLimits`],
/// [`UrdfError::Velocity`] or [`UrdfError::Inertial`] for a chain that is
/// not seven revolute joints with rates and valid inertials.
pub fn chain_from_urdf_str(xml: &str, opts: &UrdfOptions) -> Result<ChainSpec, UrdfError> {
    let robot = parse(xml, None)?;
    Ok(Chain::of(&robot, opts)?.spec)
}

/// An arm loaded from URDF with what it was built from.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfArm {
    /// The arm.
    pub arm: Arm,
    /// The chain it was built from ([`melarm_core::Arm::from_chain`]'s
    /// input; building it again gives the same arm).
    pub chain: ChainSpec,
    /// The seven moving joints' URDF names, from the base.
    pub joints: [String; 7],
    /// The base link.
    pub base: String,
    /// The tip link.
    pub tip: String,
}

/// As [`arm_from_urdf`], with the chain, the joint names and the links.
///
/// # Errors
/// As [`arm_from_urdf`].
pub fn load_urdf<P: AsRef<Path>>(path: P, opts: &UrdfOptions) -> Result<UrdfArm, UrdfError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| UrdfError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let text = String::from_utf8(bytes).map_err(|e| UrdfError::Parse {
        path: Some(path.to_path_buf()),
        message: format!("the file is not UTF-8 text ({e})"),
    })?;
    let robot = parse(&text, Some(path))?;
    Chain::of(&robot, opts)?.arm()
}

/// As [`arm_from_urdf_str`], with the chain, the joint names and the links.
///
/// # Errors
/// As [`arm_from_urdf_str`].
pub fn load_urdf_str(xml: &str, opts: &UrdfOptions) -> Result<UrdfArm, UrdfError> {
    let robot = parse(xml, None)?;
    Chain::of(&robot, opts)?.arm()
}

fn parse(xml: &str, path: Option<&Path>) -> Result<Robot, UrdfError> {
    urdf_rs::read_from_string(xml).map_err(|e| UrdfError::Parse {
        path: path.map(Path::to_path_buf),
        message: e.to_string(),
    })
}

/// A chain found in a URDF: the core's input and the moving joints' names.
struct Chain {
    spec: ChainSpec,
    names: [String; 7],
    base: String,
    tip: String,
}

/// The URDF's tree: joints by child link and by parent link.
struct Tree<'a> {
    robot: &'a Robot,
    /// The joint whose child each link is.
    parent: HashMap<&'a str, usize>,
    /// The joints whose parent each link is, in file order.
    children: HashMap<&'a str, Vec<usize>>,
    links: HashMap<&'a str, usize>,
}

impl<'a> Tree<'a> {
    fn new(robot: &'a Robot) -> Result<Tree<'a>, UrdfError> {
        let mut links = HashMap::new();
        for (i, l) in robot.links.iter().enumerate() {
            if links.insert(l.name.as_str(), i).is_some() {
                return Err(UrdfError::DuplicateName {
                    kind: "link",
                    name: l.name.clone(),
                });
            }
        }
        let mut names = HashSet::new();
        let mut parent: HashMap<&str, usize> = HashMap::new();
        let mut children: HashMap<&str, Vec<usize>> = HashMap::new();
        for (i, j) in robot.joints.iter().enumerate() {
            if !names.insert(j.name.as_str()) {
                return Err(UrdfError::DuplicateName {
                    kind: "joint",
                    name: j.name.clone(),
                });
            }
            for link in [&j.parent.link, &j.child.link] {
                if !links.contains_key(link.as_str()) {
                    return Err(UrdfError::UndeclaredLink {
                        joint: j.name.clone(),
                        link: link.clone(),
                    });
                }
            }
            if let Some(&other) = parent.get(j.child.link.as_str()) {
                return Err(UrdfError::TwoParents {
                    link: j.child.link.clone(),
                    joints: [robot.joints[other].name.clone(), j.name.clone()],
                });
            }
            parent.insert(j.child.link.as_str(), i);
            children.entry(j.parent.link.as_str()).or_default().push(i);
        }
        Ok(Tree {
            robot,
            parent,
            children,
            links,
        })
    }

    fn link_names(&self) -> Vec<String> {
        self.robot.links.iter().map(|l| l.name.clone()).collect()
    }

    /// The named link, or the error naming every link.
    fn link(&self, role: &'static str, name: &str) -> Result<&'a str, UrdfError> {
        match self.links.get(name) {
            Some(&i) => Ok(self.robot.links[i].name.as_str()),
            None => Err(UrdfError::MissingLink {
                role,
                name: name.to_string(),
                links: self.link_names(),
            }),
        }
    }

    fn root(&self) -> Result<&'a str, UrdfError> {
        let roots: Vec<&str> = self
            .robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|l| !self.parent.contains_key(l))
            .collect();
        match roots[..] {
            [r] => Ok(r),
            _ => Err(UrdfError::Roots {
                roots: roots.iter().map(|s| s.to_string()).collect(),
            }),
        }
    }

    /// The links below `base` that have no child, in file order.
    fn leaves(&self, base: &'a str) -> Vec<&'a str> {
        let mut below = HashSet::new();
        let mut stack = vec![base];
        // Each link has one parent, so the walk is a tree walk; the set
        // only guards against a cycle through the base.
        while let Some(l) = stack.pop() {
            if !below.insert(l) {
                continue;
            }
            for &j in self.children.get(l).map_or(&[][..], Vec::as_slice) {
                stack.push(self.robot.joints[j].child.link.as_str());
            }
        }
        self.robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|l| below.contains(l) && !self.children.contains_key(l))
            .collect()
    }

    /// The joints from `base` down to `tip`, in order.
    fn path(&self, base: &str, tip: &str) -> Result<Vec<usize>, UrdfError> {
        let none = || UrdfError::NoChain {
            base: base.to_string(),
            tip: tip.to_string(),
        };
        let mut path = Vec::new();
        let mut at = tip;
        while at != base {
            // More steps than joints: a cycle above the tip.
            if path.len() > self.robot.joints.len() {
                return Err(none());
            }
            let &j = self.parent.get(at).ok_or_else(none)?;
            path.push(j);
            at = self.robot.joints[j].parent.link.as_str();
        }
        path.reverse();
        Ok(path)
    }

    /// The mass and centre of gravity, in `link`'s frame, of `link` and
    /// every link attached to it by fixed joints, recursively.
    fn body(&self, link: &'a str) -> Result<(f64, Vec3), UrdfError> {
        let mut parts: Vec<(f64, Vec3)> = Vec::new();
        let mut seen = HashSet::new();
        // (link, its frame in the body's frame; None for the body's own
        // link, so that its numbers are used as written).
        let mut stack: Vec<(&str, Option<Frame>)> = vec![(link, None)];
        while let Some((l, frame)) = stack.pop() {
            if !seen.insert(l) {
                continue;
            }
            let inertial = &self.robot.links[self.links[l]].inertial;
            let m = inertial.mass.value;
            if !(m.is_finite() && m >= 0.0) {
                return Err(UrdfError::Inertial {
                    link: l.to_string(),
                    what: "mass",
                    value: m,
                    reason: "must be finite and not negative",
                });
            }
            let xyz = inertial.origin.xyz.0;
            if let Some(bad) = xyz.iter().find(|v| !v.is_finite()) {
                return Err(UrdfError::Inertial {
                    link: l.to_string(),
                    what: "origin",
                    value: *bad,
                    reason: "must be finite",
                });
            }
            if m > 0.0 {
                let c = Vec3::from(xyz);
                parts.push((m, frame.map_or(c, |f| f.point(&c))));
            }
            for &j in self.children.get(l).map_or(&[][..], Vec::as_slice) {
                let joint = &self.robot.joints[j];
                if joint.joint_type == JointType::Fixed {
                    let o = origin(joint);
                    let f = frame.map_or(o, |f| f.then(&o));
                    stack.push((joint.child.link.as_str(), Some(f)));
                }
            }
        }
        Ok(match parts[..] {
            [] => (0.0, Vec3::zeros()),
            // One massive link: its centre as written (no rounding).
            [(m, c)] => (m, c),
            _ => {
                let total: f64 = parts.iter().map(|p| p.0).sum();
                let first: Vec3 = parts.iter().map(|(m, c)| c * *m).sum();
                (total, first / total)
            }
        })
    }
}

fn origin(j: &urdf_rs::Joint) -> Frame {
    Frame::from_xyz_rpy(j.origin.xyz.0, j.origin.rpy.0)
}

fn type_name(t: &JointType) -> &'static str {
    match t {
        JointType::Revolute => "revolute",
        JointType::Continuous => "continuous",
        JointType::Prismatic => "prismatic",
        JointType::Fixed => "fixed",
        JointType::Floating => "floating",
        JointType::Planar => "planar",
        JointType::Spherical => "spherical",
    }
}

impl Chain {
    fn of(robot: &Robot, opts: &UrdfOptions) -> Result<Chain, UrdfError> {
        let tree = Tree::new(robot)?;
        let base = match &opts.base {
            Some(b) => tree.link("base", b)?,
            None => tree.root()?,
        };
        let tip = match &opts.tip {
            Some(t) => tree.link("tip", t)?,
            None => match tree.leaves(base)[..] {
                [leaf] => leaf,
                ref leaves => {
                    return Err(UrdfError::SeveralLeaves {
                        base: base.to_string(),
                        leaves: leaves.iter().map(|s| s.to_string()).collect(),
                    });
                }
            },
        };
        let path = tree.path(base, tip)?;
        let joints: Vec<&urdf_rs::Joint> = path.iter().map(|&j| &robot.joints[j]).collect();
        for j in &joints {
            let kind = match j.joint_type {
                JointType::Revolute | JointType::Continuous | JointType::Fixed => {
                    if j.mimic.is_some() && j.joint_type != JointType::Fixed {
                        Some("a mimic joint".to_string())
                    } else {
                        None
                    }
                }
                ref t => Some(type_name(t).to_string()),
            };
            if let Some(kind) = kind {
                return Err(UrdfError::UnsupportedJoint {
                    joint: j.name.clone(),
                    kind,
                });
            }
        }
        let moving: Vec<&urdf_rs::Joint> = joints
            .iter()
            .copied()
            .filter(|j| j.joint_type != JointType::Fixed)
            .collect();
        if moving.len() != 7 {
            return Err(UrdfError::JointCount {
                base: base.to_string(),
                tip: tip.to_string(),
                joints: moving.iter().map(|j| j.name.clone()).collect(),
            });
        }
        let of_type = |t: JointType| -> Vec<String> {
            moving
                .iter()
                .filter(|j| j.joint_type == t)
                .map(|j| j.name.clone())
                .collect()
        };
        let (revolute, continuous) = (of_type(JointType::Revolute), of_type(JointType::Continuous));
        if !revolute.is_empty() && !continuous.is_empty() {
            return Err(UrdfError::MixedLimits {
                revolute,
                continuous,
            });
        }
        let limited = continuous.is_empty();
        let mut spec = ChainSpec {
            limited,
            gravity: opts.gravity,
            ..ChainSpec::default()
        };
        // The fixed joints since the last moving joint (or the base).
        let mut pending: Option<Frame> = None;
        let mut k = 0;
        for j in &joints {
            let o = origin(j);
            let at = pending.map_or(o, |p| p.then(&o));
            if j.joint_type == JointType::Fixed {
                pending = Some(at);
                continue;
            }
            pending = None;
            let v = j.limit.velocity;
            if !(v.is_finite() && v > 0.0) {
                return Err(UrdfError::Velocity {
                    joint: j.name.clone(),
                    value: v,
                });
            }
            let (mass, com) = tree.body(j.child.link.as_str())?;
            let d = ChainJoint::default();
            spec.joints[k] = ChainJoint {
                origin: at,
                axis: Vec3::from(j.axis.xyz.0),
                lower: if limited { j.limit.lower } else { d.lower },
                upper: if limited { j.limit.upper } else { d.upper },
                rate: v,
                mass,
                com,
            };
            k += 1;
        }
        spec.tip = pending.unwrap_or(Frame::IDENTITY);
        let names = core::array::from_fn(|i| moving[i].name.clone());
        Ok(Chain {
            spec,
            names,
            base: base.to_string(),
            tip: tip.to_string(),
        })
    }

    /// The arm, the core's errors naming the URDF's joints.
    fn arm(self) -> Result<UrdfArm, UrdfError> {
        let arm = Arm::from_chain(&self.spec).map_err(|e| self.named(e))?;
        Ok(UrdfArm {
            arm,
            chain: self.spec,
            joints: self.names,
            base: self.base,
            tip: self.tip,
        })
    }

    fn named(&self, e: melarm_core::Error) -> UrdfError {
        let name = |j: u8| {
            self.names
                .get(usize::from(j).wrapping_sub(1))
                .cloned()
                .unwrap_or_else(|| format!("#{j}"))
        };
        match e {
            melarm_core::Error::NotSrs {
                joints,
                what,
                value,
                tolerance,
            } => UrdfError::NotSrs {
                joints: joints.map(name),
                what,
                value,
                tolerance,
            },
            melarm_core::Error::InvalidParameter { name: p, .. } => UrdfError::Core {
                joint: joint_index(p).map(|i| self.names[i].clone()),
                source: e,
            },
            melarm_core::Error::NonFinite { what } => UrdfError::Core {
                joint: joint_index(what).map(|i| self.names[i].clone()),
                source: e,
            },
            _ => UrdfError::Core {
                joint: None,
                source: e,
            },
        }
    }
}

/// `i` of a core parameter name `"joints[i]..."`.
fn joint_index(name: &str) -> Option<usize> {
    let rest = name.strip_prefix("joints[")?;
    let (i, _) = rest.split_once(']')?;
    i.parse().ok().filter(|&i| i < 7)
}
