//! URDF -> [`Model`]: validation, depth-first joint ordering, merging of fixed joints.

use std::borrow::Cow;
use std::collections::{HashMap, HashSet};
use std::path::Path;

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use super::model::{BodyPart, Frame, Joint, JointKind, JointLimits, Model};
use crate::error::{ModelError, MAX_MODEL_SCALE};
use crate::spatial::{Inertia, Se3};

/// Relative tolerance of the inertia checks (positive semi-definite, triangle inequality); the
/// scale it is relative to is in [`inertia_defect`].
const INERTIA_TOL: f64 = 1e-9;

impl Model {
    /// Loads a URDF file. Meshes are never opened.
    pub fn from_urdf_file(path: impl AsRef<Path>) -> Result<Model, ModelError> {
        let path = path.as_ref();
        let text = crate::files::read_text_limited(path, crate::files::MAX_INPUT_BYTES).map_err(
            |source| ModelError::Io {
                path: path.to_path_buf(),
                source,
            },
        )?;
        Model::from_urdf_str(&text).map_err(|e| ModelError::InFile {
            path: path.to_path_buf(),
            source: Box::new(e),
        })
    }

    /// Loads a URDF document from a string.
    ///
    /// Inertias: non-finite numbers are refused. A link on the fixed base (the root, or fixed to
    /// it through fixed joints only) never enters the dynamics, so a negative mass or a
    /// non-physical inertia there is only a warning in [`Model::warnings`]. On a moving body, a
    /// link with negative mass or an inertia that is not positive semi-definite is refused; the
    /// triangle inequality of the principal moments is required of the body (its links merged
    /// through fixed joints), and a link that breaks it alone inside a physical body is a warning.
    /// Violations within 1e-9 of the inertia's scale (its largest entry, or `m |c|^2` about the
    /// carrying joint's frame if larger) are round-off. `<texture>` elements without `filename`
    /// (visual only) are ignored. A revolute or prismatic joint without the `<limit>` the URDF
    /// spec requires loads with no limits and a warning (Pinocchio accepts it too). Finite
    /// numbers whose dynamics would overflow are refused ([`ModelError::OutOfScale`]): a joint or
    /// frame farther than [`MAX_MODEL_SCALE`] m from the base (offsets on its path, plus the finite
    /// ranges of prismatic joints), or a moving link whose mass, inertia entries or inertia about
    /// the base `m (r + |c|)^2` exceed it.
    pub fn from_urdf_str(text: &str) -> Result<Model, ModelError> {
        let (robot, without_limit) = parse(text)?;
        let mut builder = Builder::new(&robot)?;
        builder.without_limit = without_limit;
        builder.build()
    }

    /// Builds the model from an already parsed `urdf_rs::Robot`.
    pub fn from_urdf_robot(robot: &urdf_rs::Robot) -> Result<Model, ModelError> {
        Builder::new(robot)?.build()
    }
}

/// Parses with urdf-rs, turning its errors (and panics) into [`ModelError::Parse`] that says
/// where: the line and the element (`joint 'j2'`, or `<inertia>` when unnamed). Used by the
/// animation only (it draws the URDF's geometry, which the model does not keep).
#[cfg(feature = "animation")]
pub(crate) fn parse_robot(text: &str) -> Result<urdf_rs::Robot, ModelError> {
    Ok(parse(text)?.0)
}

/// [`parse_robot`], with the joints that have no `<limit>` element: the document is read once
/// by the XML reader for what urdf-rs does not give ([`Scan`]), then once by urdf-rs.
fn parse(text: &str) -> Result<(urdf_rs::Robot, HashSet<String>), ModelError> {
    let scan = Scan::read(text)?;
    match &scan.outline {
        Ok(_) => scan.check_root()?,
        // Malformed XML: the quick scan of the tags says what it can before the parse fails.
        Err(_) => check_outline(text)?,
    }
    let blanked = scan.without_empty_textures(text);
    let text = &*blanked;
    // serde-xml-rs can panic on some malformed inputs; a library must not.
    let parsed = std::panic::catch_unwind(|| urdf_rs::read_from_string(text));
    let reason = match parsed {
        Ok(Ok(robot)) => return Ok((robot, scan.without_limit)),
        Ok(Err(e)) => e.to_string(),
        Err(_) => "the XML parser failed on this document".to_string(),
    };
    // Offsets into the text urdf-rs read (blanking keeps lines and columns, not bytes).
    let outline = match blanked {
        Cow::Owned(_) => Scan::read(text)?.outline,
        Cow::Borrowed(_) => scan.outline,
    };
    Err(ModelError::Parse(locate_parse_error(
        text, outline, &reason,
    )))
}

/// What urdf-rs does not give, from one pass of the XML reader: the root element, the depth
/// of nesting (refused past [`MAX_DEPTH`] before urdf-rs, which recurses per level, sees it),
/// the joints without `<limit>` (urdf-rs gives them the zeros of `<limit velocity="0"/>`, so
/// only the text tells the two apart), the `<texture>`s to blank
/// ([`Scan::without_empty_textures`]) and the outline that locates a parse error.
struct Scan {
    /// The root element's name (with its prefix) and line.
    root: Option<(String, u64)>,
    without_limit: HashSet<String>,
    /// The byte ranges of the `<texture>`s without `filename` in a `<material>`.
    blank: Vec<(usize, usize)>,
    /// The document's outline, or the message that locates its XML syntax error.
    outline: Result<Outline, String>,
}

/// The state of the pass: the open elements (tag, label) and what is being read.
#[derive(Default)]
struct ScanState {
    open: Vec<(String, String)>,
    /// The top-level joint being read: (name, whether it has a `<limit>`).
    joint: Option<(String, bool)>,
    /// The texture being blanked: (depth, start offset).
    texture: Option<(usize, usize)>,
}

impl Scan {
    /// Reads `text` through once; refuses a nesting deeper than [`MAX_DEPTH`] (with its line).
    fn read(text: &str) -> Result<Scan, ModelError> {
        use xml::reader::{EventReader, XmlEvent};
        let lines = LineStarts::new(text);
        let mut reader = EventReader::new(text.as_bytes());
        let mut st = ScanState::default();
        let mut scan = Scan {
            root: None,
            without_limit: HashSet::new(),
            blank: Vec::new(),
            outline: Ok(Outline {
                top: Vec::new(),
                root_end: text.len(),
                root_line: 1,
                all_closed: false,
            }),
        };
        loop {
            let event = reader.next();
            // After an event, the reader's position is where that event starts.
            let pos = xml::common::Position::position(&reader);
            let at = lines.offset(pos);
            match event {
                Ok(XmlEvent::StartElement {
                    name, attributes, ..
                }) => scan.start(&mut st, &name, &attributes, (pos.row + 1, at))?,
                Ok(XmlEvent::EndElement { .. }) => scan.end(&mut st, text, at),
                Ok(XmlEvent::EndDocument) => break,
                Ok(_) => {}
                Err(e) => {
                    let labels: Vec<String> = st.open.into_iter().map(|o| o.1).collect();
                    scan.outline = Err(syntax_error(&labels, &e));
                    scan.blank.clear();
                    return Ok(scan);
                }
            }
        }
        if let Ok(outline) = scan.outline.as_mut() {
            outline.all_closed = st.open.is_empty();
        }
        Ok(scan)
    }

    /// An element's start at `(line, offset)`.
    fn start(
        &mut self,
        st: &mut ScanState,
        name: &xml::name::OwnedName,
        attributes: &[xml::attribute::OwnedAttribute],
        (line, at): (u64, usize),
    ) -> Result<(), ModelError> {
        let attr = |k: &str| {
            let a = attributes.iter().find(|a| a.name.local_name == k);
            a.map(|a| a.value.as_str())
        };
        let (tag, depth) = (name.local_name.as_str(), st.open.len());
        let label = element_label(tag, attr("name"));
        if let Ok(outline) = self.outline.as_mut() {
            if depth == 0 && self.root.is_none() {
                let full = (name.prefix.as_ref()).map_or(tag.to_string(), |p| format!("{p}:{tag}"));
                self.root = Some((full, line));
                outline.root_line = line;
            } else if depth == 1 {
                outline.top.push((label.clone(), line, at));
            }
        }
        if depth == 1 && tag == "joint" {
            st.joint = Some((attr("name").unwrap_or_default().to_string(), false));
        } else if let Some(j) = st.joint.as_mut().filter(|_| depth == 2 && tag == "limit") {
            j.1 = true;
        }
        let empty_texture = tag == "texture"
            && st.open.last().is_some_and(|p| p.0 == "material")
            && attr("filename").is_none();
        if empty_texture && st.texture.is_none() {
            st.texture = Some((depth, at));
        }
        st.open.push((tag.to_string(), label));
        if st.open.len() > MAX_DEPTH {
            return Err(ModelError::Parse(format!(
                "line {line}: elements nest more than {MAX_DEPTH} levels deep"
            )));
        }
        Ok(())
    }

    /// An element's end (its end tag, or its self-closing start tag) at offset `at`.
    fn end(&mut self, st: &mut ScanState, text: &str, at: usize) {
        st.open.pop();
        let depth = st.open.len();
        if let Some((_, start)) = st.texture.filter(|&(d, _)| d == depth) {
            self.blank.push((start, tag_end(text, at)));
            st.texture = None;
        }
        if depth == 1 {
            if let Some((name, false)) = st.joint.take() {
                self.without_limit.insert(name);
            }
        }
        if depth == 0 {
            if let Ok(outline) = self.outline.as_mut() {
                outline.root_end = at;
            }
        }
    }

    /// The root element is `<robot>` (a document without elements is left to the parse).
    fn check_root(&self) -> Result<(), ModelError> {
        match &self.root {
            Some((name, line)) if name != "robot" => Err(ModelError::Parse(format!(
                "line {line}: the root element is <{name}>, not <robot>"
            ))),
            _ => Ok(()),
        }
    }

    /// `text` with every `<texture>` of a `<material>` that has no `filename` blanked out: each
    /// of its characters but line breaks turned into a space, so that every other element keeps
    /// its line and column for error messages. urdf-rs requires the attribute; urdfdom (hence
    /// Pinocchio) does not, and exported models (iCub, Romeo) write `<texture />`. Materials are
    /// visual only, which iivs does not read, so nothing is lost and nothing is warned about. A
    /// document the XML reader rejects is returned as it is, for the parse to report.
    fn without_empty_textures<'t>(&self, text: &'t str) -> Cow<'t, str> {
        if self.blank.is_empty() {
            return Cow::Borrowed(text);
        }
        let mut out = String::with_capacity(text.len());
        let mut from = 0;
        for &(start, end) in &self.blank {
            out.push_str(&text[from..start]);
            out.extend(
                text[start..end]
                    .chars()
                    .map(|c| if c == '\n' || c == '\r' { c } else { ' ' }),
            );
            from = end;
        }
        out.push_str(&text[from..]);
        Cow::Owned(out)
    }
}

/// The offset just past the `>` that closes the tag starting at `start` (quoted attribute values
/// may hold `>`); the end of the text if it does not close.
fn tag_end(text: &str, start: usize) -> usize {
    let mut quote = None;
    for (i, c) in text[start..].char_indices() {
        match (quote, c) {
            // `'\u{22}'` is `"`, spelled by its code so that line-based tools reading this
            // file do not take it for the start of a string.
            (None, '\u{22}' | '\'') => quote = Some(c),
            (Some(q), _) if c == q => quote = None,
            (None, '>') => return start + i + 1,
            _ => {}
        }
    }
    text.len()
}

/// Byte offsets of line starts, to turn the XML reader's positions (row, column in characters,
/// both from 0) into offsets in the text.
struct LineStarts<'a> {
    text: &'a str,
    starts: Vec<usize>,
}

impl<'a> LineStarts<'a> {
    fn new(text: &'a str) -> Self {
        let starts = std::iter::once(0)
            .chain(text.match_indices('\n').map(|(i, _)| i + 1))
            .collect();
        LineStarts { text, starts }
    }

    fn offset(&self, p: xml::common::TextPosition) -> usize {
        let text = self.text;
        let start = self
            .starts
            .get(p.row as usize)
            .copied()
            .unwrap_or(text.len());
        text[start..]
            .char_indices()
            .nth(p.column as usize)
            .map_or(text.len(), |(i, _)| start + i)
    }
}

/// The deepest element nesting a URDF may have: real robots nest three or four levels; the
/// parser recurses per level, so an adversarial document must not reach it.
const MAX_DEPTH: usize = 64;

/// For a document the XML reader rejects (where [`Scan`] stops at the error): the root element
/// is `<robot>`, and elements nest at most [`MAX_DEPTH`] deep, by a quick scan of the tags
/// (skipping comments, CDATA, declarations and instructions) that does not need well-formed XML.
fn check_outline(text: &str) -> Result<(), ModelError> {
    let (mut depth, mut root, mut rest) = (0usize, None::<(String, usize)>, text);
    let line_of = |rest: &str| text[..text.len() - rest.len()].matches('\n').count() + 1;
    while let Some(i) = rest.find('<') {
        rest = &rest[i..];
        let skip = [
            ("<!--", "-->"),
            ("<![CDATA[", "]]>"),
            ("<?", "?>"),
            ("<!", ">"),
        ]
        .iter()
        .find(|(open, _)| rest.starts_with(open));
        if let Some((_, close)) = skip {
            let Some(end) = rest.find(close) else { break };
            rest = &rest[end + close.len()..];
            continue;
        }
        let end = rest.find('>').unwrap_or(rest.len());
        let tag = &rest[1..end];
        if tag.starts_with('/') {
            depth = depth.saturating_sub(1);
        } else if !tag.ends_with('/') {
            if depth == 0 && root.is_none() {
                let name = tag.split_whitespace().next().unwrap_or("").to_string();
                root = Some((name, line_of(rest)));
            }
            depth += 1;
            if depth > MAX_DEPTH {
                return Err(ModelError::Parse(format!(
                    "line {}: elements nest more than {MAX_DEPTH} levels deep",
                    line_of(rest)
                )));
            }
        } else if depth == 0 && root.is_none() {
            let name = tag.split_whitespace().next().unwrap_or("");
            root = Some((name.trim_end_matches('/').to_string(), line_of(rest)));
        }
        rest = &rest[end.min(rest.len())..];
        if rest.len() > 1 {
            rest = &rest[1..];
        } else {
            break;
        }
    }
    match root {
        Some((name, line)) if name != "robot" => Err(ModelError::Parse(format!(
            "line {line}: the root element is <{name}>, not <robot>"
        ))),
        _ => Ok(()),
    }
}

/// An element as an error message names it.
fn element_label(tag: &str, name: Option<&str>) -> String {
    match name {
        Some(n) if tag == "link" || tag == "joint" || tag == "robot" => format!("{tag} '{n}'"),
        Some(n) => format!("<{tag} name=\"{n}\">"),
        None => format!("<{tag}>"),
    }
}

/// Where a document urdf-rs rejected is wrong. An XML syntax error is reported at its line and
/// column, inside the innermost open element. A well-formed document is re-parsed one top-level
/// element (link, joint, material, ...) at a time, so that the first element urdf-rs rejects on
/// its own is named with its line.
fn locate_parse_error(text: &str, outline: Result<Outline, String>, reason: &str) -> String {
    let outline = match outline {
        Ok(outline) => outline,
        Err(syntax) => return syntax,
    };
    if outline.top.is_empty() && outline.all_closed && outline.root_end == text.len() {
        return format!("{reason} (the document has no <robot> element)");
    }
    if let Some(rejected) = first_rejected_element(text, &outline) {
        return rejected;
    }
    format!("<robot> (line {}): {reason}", outline.root_line)
}

/// A well-formed document as the XML reader sees it: its top-level elements and its root.
struct Outline {
    /// (label, line, start offset) of each top-level element.
    top: Vec<(String, u64, usize)>,
    /// Where the root element closes (the end of the text when it does not).
    root_end: usize,
    /// The line of the root element's start.
    root_line: u64,
    /// Whether every element opened was closed.
    all_closed: bool,
}

/// An XML syntax error at its line and column, inside the innermost open elements (from the
/// nearest named link or joint).
fn syntax_error(open: &[String], e: &xml::reader::Error) -> String {
    let p = xml::common::Position::position(e);
    let from = open
        .iter()
        .rposition(|l| l.starts_with("link '") || l.starts_with("joint '"))
        .unwrap_or(open.len().saturating_sub(1));
    let inside = if open.is_empty() {
        String::new()
    } else {
        format!(", inside {}", open[from..].join(" > "))
    };
    format!(
        "line {}, column {}{inside}: {}",
        p.row + 1,
        p.column + 1,
        e.msg()
    )
}

/// Re-parses each top-level element alone in a `<robot>`; the first one urdf-rs rejects, named
/// with its line and the reason.
fn first_rejected_element(text: &str, outline: &Outline) -> Option<String> {
    let top = &outline.top;
    for (i, (label, line, start)) in top.iter().enumerate() {
        let end = top.get(i + 1).map_or(outline.root_end, |t| t.2);
        let one = format!(
            "<robot name=\"r\">{}</robot>",
            &text[*start..end.max(*start)]
        );
        let alone = std::panic::catch_unwind(|| urdf_rs::read_from_string(&one));
        match alone {
            Ok(Ok(_)) => {}
            Ok(Err(e)) => return Some(format!("{label} (line {line}): {e}")),
            Err(_) => {
                return Some(format!(
                    "{label} (line {line}): the XML parser failed on it"
                ))
            }
        }
    }
    None
}

fn finite(element: &str, field: &'static str, values: &[f64]) -> Result<(), ModelError> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(&value) => Err(ModelError::NonFinite {
            element: element.to_string(),
            field,
            value,
        }),
        None => Ok(()),
    }
}

fn pose(element: &str, p: &urdf_rs::Pose) -> Result<Se3, ModelError> {
    finite(element, "origin xyz", &p.xyz.0)?;
    finite(element, "origin rpy", &p.rpy.0)?;
    Ok(Se3::from_xyz_rpy(p.xyz.0, p.rpy.0))
}

/// A link's inertial as the file gives it, in the link frame. Only finiteness is checked here;
/// what is physical depends on where the link ends up (see [`Builder::visit_link`]).
fn link_inertia(link: &urdf_rs::Link) -> Result<Inertia, ModelError> {
    let element = format!("link '{}'", link.name);
    let i = &link.inertial;
    let m = i.mass.value;
    finite(&element, "mass", &[m])?;
    let t = &i.inertia;
    finite(
        &element,
        "inertia",
        &[t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz],
    )?;
    let inertia = Matrix3::new(
        t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
    );
    let origin = pose(&element, &i.origin)?;
    Ok(Inertia::new(m, Vector3::zeros(), inertia).transformed(&origin))
}

/// How a rotational inertia about the centre of mass fails to be physical.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Defect {
    /// A principal moment is negative: the spatial inertia is indefinite.
    NotPositiveSemiDefinite([f64; 3]),
    /// Positive semi-definite, but one principal moment exceeds the sum of the other two: no
    /// distribution of non-negative mass has it, though the dynamics stay well posed.
    Triangle([f64; 3]),
}

impl std::fmt::Display for Defect {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Defect::NotPositiveSemiDefinite([a, b, c]) => write!(
                f,
                "not positive semi-definite (principal moments {a:.6e}, {b:.6e}, {c:.6e})"
            ),
            Defect::Triangle([a, b, c]) => write!(
                f,
                "principal moments {a:.6e}, {b:.6e}, {c:.6e} break the triangle inequality"
            ),
        }
    }
}

/// Checks the rotational inertia of `i` (a link or a body, in the frame of the joint that
/// carries it). Deviations up to [`INERTIA_TOL`] of the inertia's scale are round-off: the
/// scale is the larger of its largest entry and `m |c|^2`, the parallel-axis term its mass adds
/// about that frame, i.e. the size of what it contributes to the mass matrix. (Exported CAD
/// inertias of point-like links hold float noise such as `-5.42101e-20` = `-2^-64`, which only
/// the second term recognizes as round-off.)
fn inertia_defect(i: &Inertia) -> Option<Defect> {
    let scale = i
        .inertia
        .abs()
        .max()
        .max(i.mass * i.com.norm_squared())
        .max(f64::MIN_POSITIVE);
    let tol = INERTIA_TOL * scale;
    let eig = SymmetricEigen::new(i.inertia).eigenvalues;
    let mut moments = [eig[0], eig[1], eig[2]];
    moments.sort_by(f64::total_cmp);
    let [a, b, c] = moments;
    if a < -tol {
        return Some(Defect::NotPositiveSemiDefinite(moments));
    }
    if a + b < c - tol {
        return Some(Defect::Triangle(moments));
    }
    None
}

struct Builder<'a> {
    robot: &'a urdf_rs::Robot,
    link_index: HashMap<&'a str, usize>,
    /// Joints whose parent is each link, in file order.
    child_joints: Vec<Vec<usize>>,
    model: Model,
    visited: Vec<bool>,
    /// Links of moving bodies whose own inertia breaks the triangle inequality: (carrying joint,
    /// link, defect). Decided once the body is complete (see [`Builder::check_bodies`]).
    triangle_parts: Vec<(usize, String, Defect)>,
    /// Joints the text gives no `<limit>`: a revolute or prismatic one is warned about, and
    /// the zeros urdf-rs fills in are not reported as the URDF's limits.
    without_limit: HashSet<String>,
    /// Per moving joint: how far its frame can be from the base (the norms of the offsets on
    /// its path, plus the finite ranges of the prismatic joints on it), for [`within_scale`].
    reach: Vec<f64>,
}

impl<'a> Builder<'a> {
    fn new(robot: &'a urdf_rs::Robot) -> Result<Self, ModelError> {
        if robot.links.is_empty() {
            return Err(ModelError::Empty);
        }
        let mut link_index = HashMap::new();
        for (i, l) in robot.links.iter().enumerate() {
            if link_index.insert(l.name.as_str(), i).is_some() {
                return Err(ModelError::DuplicateName {
                    kind: "link",
                    name: l.name.clone(),
                });
            }
        }
        let mut joint_names = HashMap::new();
        let mut parent_of: Vec<Option<usize>> = vec![None; robot.links.len()];
        let mut child_joints = vec![Vec::new(); robot.links.len()];
        for (ji, j) in robot.joints.iter().enumerate() {
            if joint_names.insert(j.name.as_str(), ji).is_some() {
                return Err(ModelError::DuplicateName {
                    kind: "joint",
                    name: j.name.clone(),
                });
            }
            let find = |role: &'static str, link: &str| {
                link_index
                    .get(link)
                    .copied()
                    .ok_or_else(|| ModelError::MissingLink {
                        joint: j.name.clone(),
                        role,
                        link: link.to_string(),
                    })
            };
            let p = find("parent", &j.parent.link)?;
            let c = find("child", &j.child.link)?;
            if let Some(other) = parent_of[c] {
                return Err(ModelError::SeveralParents {
                    link: j.child.link.clone(),
                    first: robot.joints[other].name.clone(),
                    second: j.name.clone(),
                });
            }
            parent_of[c] = Some(ji);
            child_joints[p].push(ji);
        }
        let roots: Vec<usize> = (0..robot.links.len())
            .filter(|&l| parent_of[l].is_none())
            .collect();
        let root = match roots.as_slice() {
            [] => return Err(ModelError::NoRoot),
            [r] => *r,
            many => {
                return Err(ModelError::MultipleRoots(
                    many.iter().map(|&l| robot.links[l].name.clone()).collect(),
                ))
            }
        };
        let model = Model {
            name: robot.name.clone(),
            joints: Vec::new(),
            inertias: Vec::new(),
            body_parts: Vec::new(),
            frames: Vec::new(),
            gravity: Vector3::new(0.0, 0.0, -9.81),
            root_link: robot.links[root].name.clone(),
            warnings: Vec::new(),
            base_mass: 0.0,
        };
        let visited = vec![false; robot.links.len()];
        Ok(Builder {
            robot,
            link_index,
            child_joints,
            model,
            visited,
            triangle_parts: Vec::new(),
            without_limit: HashSet::new(),
            reach: Vec::new(),
        })
    }

    fn build(mut self) -> Result<Model, ModelError> {
        let root = self.link_index[self.model.root_link.as_str()];
        self.visit_link(root, None, Se3::identity())?;
        // Explicit stack (no recursion): (joint, carrier of its parent link, parent link placement).
        // Children are pushed in reverse so that they pop in file order: depth-first pre-order,
        // and a moving joint gets its index only when reached, so `parent < child` holds.
        let mut stack: Vec<(usize, Option<usize>, Se3)> = Vec::new();
        let push_children =
            |stack: &mut Vec<_>, b: &Self, link: usize, c: Option<usize>, x: Se3| {
                stack.extend(b.child_joints[link].iter().rev().map(|&ji| (ji, c, x)));
            };
        push_children(&mut stack, &self, root, None, Se3::identity());
        while let Some((ji, carrier, x)) = stack.pop() {
            let (child, carrier, x) = self.child(ji, carrier, &x)?;
            self.visit_link(child, carrier, x)?;
            push_children(&mut stack, &self, child, carrier, x);
        }
        if let Some(l) = self.visited.iter().position(|v| !v) {
            return Err(ModelError::Cycle(self.robot.links[l].name.clone()));
        }
        self.check_bodies()?;
        for (j, inertia) in self.model.inertias.iter().enumerate() {
            if inertia.mass == 0.0 && inertia.inertia.norm() == 0.0 && !self.has_moving_child(j) {
                let name = &self.model.joints[j].name;
                self.model
                    .warnings
                    .push(format!("joint '{name}' moves a massless body"));
            }
        }
        Ok(self.model)
    }

    /// Records link `link` as a frame on `carrier` and adds its inertia to the carrier's body.
    ///
    /// The inertia checks, by where the link ends up:
    /// - on the fixed base (the root, or fixed to it through fixed joints only), its inertia never
    ///   enters the dynamics (it only counts in `base_mass`): a negative mass or a non-physical
    ///   inertia is a warning, not an error;
    /// - on a moving body, a negative mass or an inertia that is not positive semi-definite (beyond
    ///   round-off, see [`inertia_defect`]) is refused: every link's own spatial inertia must be
    ///   positive semi-definite (the per-link terms of [`crate::task`] rely on it). A link that is
    ///   positive semi-definite but breaks the triangle inequality is judged with its body (see
    ///   [`Builder::check_bodies`]).
    ///
    /// Non-finite numbers are refused wherever they are.
    fn visit_link(
        &mut self,
        link: usize,
        carrier: Option<usize>,
        x: Se3,
    ) -> Result<(), ModelError> {
        if std::mem::replace(&mut self.visited[link], true) {
            return Err(ModelError::Cycle(self.robot.links[link].name.clone()));
        }
        let l = &self.robot.links[link];
        let inertia = link_inertia(l)?.transformed(&x);
        match carrier {
            Some(j) => {
                within_scale(&format!("link '{}'", l.name), &self.link_scale(j, &inertia))?;
                if inertia.mass < 0.0 {
                    return Err(ModelError::NegativeMass {
                        link: l.name.clone(),
                        mass: inertia.mass,
                    });
                }
                match inertia_defect(&inertia) {
                    Some(d @ Defect::NotPositiveSemiDefinite(_)) => {
                        return Err(ModelError::InvalidInertia {
                            link: l.name.clone(),
                            reason: d.to_string(),
                        })
                    }
                    Some(d @ Defect::Triangle(_)) => {
                        self.triangle_parts.push((j, l.name.clone(), d));
                    }
                    None => {}
                }
                self.model.inertias[j] = self.model.inertias[j].combined(&inertia);
                if inertia.mass != 0.0 || inertia.inertia.norm() != 0.0 {
                    self.model.body_parts[j].push(BodyPart {
                        link: l.name.clone(),
                        inertia,
                    });
                }
            }
            None => {
                let problem = if inertia.mass < 0.0 {
                    Some(format!("negative mass {}", inertia.mass))
                } else {
                    inertia_defect(&inertia).map(|d| format!("inertia is not physical: {d}"))
                };
                if let Some(problem) = problem {
                    self.model.warnings.push(format!(
                        "link '{}': {problem}; loaded anyway: the link is fixed to the base, so its \
                         inertia never enters the dynamics",
                        l.name
                    ));
                }
                self.model.base_mass += inertia.mass;
            }
        }
        self.model.frames.push(Frame {
            name: l.name.clone(),
            parent_joint: carrier,
            placement: x,
        });
        Ok(())
    }

    /// The triangle inequality, on the bodies that have a link breaking it. What enters the
    /// dynamics is a body's inertia: all its links merged through fixed joints. A body whose
    /// merged inertia satisfies the inequality (within round-off, see [`inertia_defect`]) is a
    /// physical rigid body, and the links that break it alone (typically placeholder inertias of
    /// small sensors or tips fixed to a larger link) are warnings; a body that breaks it is
    /// refused, named by its first such link.
    fn check_bodies(&mut self) -> Result<(), ModelError> {
        for (j, link, defect) in std::mem::take(&mut self.triangle_parts) {
            let joint = &self.model.joints[j].name;
            let parts = &self.model.body_parts[j];
            match inertia_defect(&self.model.inertias[j]) {
                Some(body) => {
                    let reason = if parts.len() <= 1 {
                        defect.to_string()
                    } else {
                        format!(
                            "{defect}, and so does the body of joint '{joint}' it is fixed to \
                             (merged inertia: {body})"
                        )
                    };
                    return Err(ModelError::InvalidInertia { link, reason });
                }
                None => {
                    let others: Vec<&str> = parts
                        .iter()
                        .map(|p| p.link.as_str())
                        .filter(|&p| p != link)
                        .collect();
                    let with = match others.as_slice() {
                        [] => String::new(),
                        [one] => format!(", with '{one}',"),
                        [first, rest @ ..] => {
                            format!(", with '{first}' and {} other links,", rest.len())
                        }
                    };
                    self.model.warnings.push(format!(
                        "link '{link}': {defect}; loaded, as the body of joint '{joint}' it is \
                         fixed to{with} satisfies it"
                    ));
                }
            }
        }
        Ok(())
    }

    /// What link inertia `i` (in the frame of joint `j`) can contribute to the dynamics: its
    /// mass, its rotational inertia, and `m (r + |c|)^2`, its inertia about the base with `r` the
    /// reach of joint `j`. `(what, value)` of the largest.
    fn link_scale(&self, j: usize, i: &Inertia) -> (String, f64) {
        let r = self.reach[j];
        let name = &self.model.joints[j].name;
        let c = safe_norm(&i.com);
        let about_base = i.mass * (r + c).powi(2);
        let candidates = [
            ("mass".to_string(), i.mass.abs()),
            ("largest inertia entry".to_string(), i.inertia.amax()),
            (
                format!(
                    "its inertia about the base m (r + |c|)^2 (mass {} kg, centre of mass {} m \
                     from joint '{name}', which is up to r = {} m from the base)",
                    short(i.mass),
                    short(c),
                    short(r)
                ),
                about_base,
            ),
        ];
        candidates
            .into_iter()
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .expect("three candidates")
    }

    fn has_moving_child(&self, j: usize) -> bool {
        self.model.joints.iter().any(|c| c.parent == Some(j))
    }

    /// Visits joint `ji`: a moving joint is appended to the model; a fixed one folds its origin into
    /// the placement. Returns the child link, its carrying joint and its placement there.
    fn child(
        &mut self,
        ji: usize,
        carrier: Option<usize>,
        x: &Se3,
    ) -> Result<(usize, Option<usize>, Se3), ModelError> {
        let j = &self.robot.joints[ji];
        let element = format!("joint '{}'", j.name);
        let origin = x.compose(&pose(&element, &j.origin)?);
        let reach = carrier.map_or(0.0, |c| self.reach[c]) + safe_norm(&origin.trans);
        within_scale(
            &element,
            &("its distance from the base (m)".to_string(), reach),
        )?;
        let child = self.link_index[j.child.link.as_str()];
        let Some(kind) = moving_kind(j)? else {
            return Ok((child, carrier, origin));
        };
        let axis = joint_axis(&element, j)?;
        let limits = joint_limits(&element, j, kind)?;
        // A prismatic joint moves its body by up to its largest finite limit.
        let travel = [limits.lower, limits.upper]
            .iter()
            .filter(|v| v.is_finite())
            .fold(0.0, |a: f64, v| a.max(v.abs()));
        let reach = if kind == JointKind::Prismatic {
            reach + travel
        } else {
            reach
        };
        within_scale(
            &element,
            &(
                "its distance from the base over its range (m)".to_string(),
                reach,
            ),
        )?;
        let no_limit = self.without_limit.contains(&j.name);
        if no_limit && kind != JointKind::Continuous {
            self.model.warnings.push(format!(
                "joint '{}' ({}) has no <limit>, which the URDF spec requires for revolute and prismatic joints: loaded with no position, effort or velocity limits",
                j.name,
                kind.as_str()
            ));
        }
        for (what, v) in [("effort", j.limit.effort), ("velocity", j.limit.velocity)] {
            if v <= 0.0 && !no_limit {
                self.model.warnings.push(format!(
                    "joint '{}': the URDF's {what} limit of {v} is read as no {what} limit",
                    j.name
                ));
            }
        }
        let mimic = j.mimic.as_ref().map(|m| m.joint.clone());
        if let Some(m) = &mimic {
            self.model.warnings.push(format!(
                "joint '{}' mimics '{m}' in the URDF; it is loaded as an independent joint",
                j.name
            ));
        }
        let index = self.model.joints.len();
        let mut joint = Joint::new(j.name.clone(), kind, axis, carrier, origin);
        joint.limits = limits;
        joint.child_link = j.child.link.clone();
        joint.mimic = mimic;
        self.model.joints.push(joint);
        self.model.inertias.push(Inertia::zero());
        self.model.body_parts.push(Vec::new());
        self.reach.push(reach);
        Ok((child, Some(index), Se3::identity()))
    }
}

/// |v| without overflow for components beyond 1e154 (and without underflow for tiny ones).
fn safe_norm(v: &Vector3<f64>) -> f64 {
    let big = v.amax();
    if big > 0.0 && big.is_finite() {
        big * (v / big).norm()
    } else {
        big
    }
}

/// A number in a message: plain where that is short, else in exponent form.
fn short(x: f64) -> String {
    if x == 0.0 || (1e-3..1e6).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// `(what, value)` at most [`MAX_MODEL_SCALE`] (and not NaN), or the error naming `element`.
fn within_scale(element: &str, (what, value): &(String, f64)) -> Result<(), ModelError> {
    if *value <= MAX_MODEL_SCALE {
        return Ok(());
    }
    Err(ModelError::OutOfScale {
        element: element.to_string(),
        what: what.clone(),
        value: *value,
    })
}

/// The kind of a moving joint; `None` for a fixed joint.
fn moving_kind(j: &urdf_rs::Joint) -> Result<Option<JointKind>, ModelError> {
    match j.joint_type {
        urdf_rs::JointType::Fixed => Ok(None),
        urdf_rs::JointType::Revolute => Ok(Some(JointKind::Revolute)),
        urdf_rs::JointType::Continuous => Ok(Some(JointKind::Continuous)),
        urdf_rs::JointType::Prismatic => Ok(Some(JointKind::Prismatic)),
        ref other => Err(ModelError::UnsupportedJoint {
            joint: j.name.clone(),
            kind: format!("{other:?}").to_lowercase(),
        }),
    }
}

/// A moving joint's axis: finite and not zero (normalised where the joint is built).
fn joint_axis(element: &str, j: &urdf_rs::Joint) -> Result<Vector3<f64>, ModelError> {
    finite(element, "axis", &j.axis.xyz.0)?;
    let axis = Vector3::from(j.axis.xyz.0);
    // Scaled by its largest component first: (1e308, 1e308, 0) has an infinite norm, and
    // normalising it directly would give zero.
    let big = axis.amax();
    if big.is_nan() || big <= 0.0 || (axis / big).norm() * big < 1e-12 {
        return Err(ModelError::ZeroAxis(j.name.clone()));
    }
    Ok(axis / big)
}

/// A moving joint's limits: a continuous joint, or one with lower = upper = 0, has no position
/// limits; an effort or velocity limit that is not positive is no limit.
fn joint_limits(
    element: &str,
    j: &urdf_rs::Joint,
    kind: JointKind,
) -> Result<JointLimits, ModelError> {
    let lim = &j.limit;
    // In URDF 1.2 an omitted limit is no limit: urdf-rs gives -inf / inf for it. Any other
    // non-finite value (NaN, a lower limit of +inf, ...) is an error.
    let unbounded = |v: f64, inf: f64| if v == inf { 0.0 } else { v };
    finite(
        element,
        "limit",
        &[
            unbounded(lim.lower, f64::NEG_INFINITY),
            unbounded(lim.upper, f64::INFINITY),
            unbounded(lim.effort, f64::INFINITY),
            unbounded(lim.velocity, f64::INFINITY),
        ],
    )?;
    let positive_or_inf = |v: f64| if v > 0.0 { v } else { f64::INFINITY };
    if kind == JointKind::Continuous || (lim.lower == 0.0 && lim.upper == 0.0) {
        return Ok(JointLimits {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            effort: positive_or_inf(lim.effort),
            velocity: positive_or_inf(lim.velocity),
        });
    }
    if lim.lower > lim.upper {
        return Err(ModelError::InvertedLimits {
            joint: j.name.clone(),
            lower: lim.lower,
            upper: lim.upper,
        });
    }
    Ok(JointLimits {
        lower: lim.lower,
        upper: lim.upper,
        effort: positive_or_inf(lim.effort),
        velocity: positive_or_inf(lim.velocity),
    })
}

#[cfg(test)]
mod tests {
    use super::tag_end;

    #[test]
    fn a_tag_ends_at_its_first_unquoted_angle_bracket() {
        let text = r#"<texture name="a>b" alt='c>"d'/><next/>"#;
        let end = tag_end(text, 0);
        assert_eq!(&text[..end], r#"<texture name="a>b" alt='c>"d'/>"#);
        assert_eq!(tag_end(text, end), text.len());
        // A tag that never closes runs to the end of the text.
        let open = r#"<texture name="a>"#;
        assert_eq!(tag_end(open, 0), open.len());
    }
}
