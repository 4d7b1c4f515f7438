//! Meshes read from the files people export: Gmsh `.msh` (format 4.1, ASCII) with triangles
//! or tetrahedra, and Wavefront `.obj` triangle sheets. Errors name the file's line.
//!
//! What a scenario gets from a file ([`read`]):
//! - the elements: in 2D the 3-node triangles (Gmsh element type 2, in entities of dimension
//!   2; an OBJ's faces, a polygon split into a fan of triangles from its first vertex), in 3D
//!   the 4-node tetrahedra (Gmsh type 4, in entities of dimension 3). Gmsh's lower-dimensional
//!   elements (points, lines, and in 3D the surface triangles) are skipped; another element
//!   type where the elements are (quadrangles, second order) is refused.
//! - the nodes those elements use, in the order of the file, as particles `0, 1, ...`; the
//!   file's own node numbers (Gmsh node tags, OBJ vertex numbers from 1) are kept beside them.
//! - every element turned to positive orientation (counter-clockwise in 2D, positive volume
//!   in 3D) by swapping its last two nodes when it is not; a degenerate element (zero area or
//!   volume) is refused.
//!
//! In 2D a node's third coordinate must be 0: the sheet lies in the `xy` plane.

use std::collections::HashMap;
use std::fmt;

/// A mesh file's format, from its extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Gmsh `.msh`, version 4.1 ASCII.
    Msh,
    /// Wavefront `.obj`.
    Obj,
}

impl Format {
    /// The format of a file name (`.msh` or `.obj`, in any case).
    pub fn of(name: &str) -> Option<Self> {
        let ext = name.rsplit_once('.')?.1.to_ascii_lowercase();
        match ext.as_str() {
            "msh" => Some(Self::Msh),
            "obj" => Some(Self::Obj),
            _ => None,
        }
    }
}

/// A problem in a mesh file, at its 1-based line (0: the file as a whole).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MeshFileError {
    /// 1-based line, 0 when the file as a whole is wrong (it ends early, has no elements).
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for MeshFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line > 0 {
            write!(f, "line {}: ", self.line)?;
        }
        f.write_str(&self.message)
    }
}

impl std::error::Error for MeshFileError {}

/// A mesh as a scenario uses it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshFile {
    /// The used nodes' positions (`dims` coordinates), in file order.
    pub positions: Vec<Vec<f64>>,
    /// Each node's number in the file (Gmsh node tag, OBJ vertex number from 1).
    pub numbers: Vec<u64>,
    /// The elements, `dims + 1` node indices each, positively oriented.
    pub elements: Vec<Vec<usize>>,
    /// Gmsh's named physical groups (of any dimension): each name with the nodes of its
    /// elements that are particles, in file order.
    pub groups: Vec<(String, Vec<usize>)>,
}

impl MeshFile {
    /// The particle of the file's node `number`.
    pub fn particle(&self, number: u64) -> Option<usize> {
        self.numbers.iter().position(|&n| n == number)
    }

    /// The particles of the physical group `name`.
    pub fn group(&self, name: &str) -> Option<&[usize]> {
        self.groups.iter().find(|(n, _)| n == name).map(|(_, nodes)| &nodes[..])
    }
}

/// What a file gives before the mesh is made: nodes, elements, named groups of node indices.
type Parts = (Vec<Node>, Vec<Element>, Vec<(String, Vec<usize>)>);

fn err<T>(line: usize, message: impl Into<String>) -> Result<T, MeshFileError> {
    Err(MeshFileError { line, message: message.into() })
}

/// A node as read: its number, position (3 coordinates) and line.
struct Node {
    number: u64,
    position: [f64; 3],
    line: usize,
}

/// An element as read: node indices into the read nodes, and its line.
struct Element {
    nodes: Vec<usize>,
    line: usize,
}

/// Reads a mesh of `dims` (2 or 3) dimensions from the text of a file in `format`.
///
/// # Errors
///
/// A [`MeshFileError`] naming the line of the first problem: a malformed or unsupported
/// section, an element naming a node the file does not have, a degenerate element, a 2D node
/// off the `xy` plane, a file with no elements of the dimension.
pub fn read(text: &str, format: Format, dims: usize) -> Result<MeshFile, MeshFileError> {
    if !(dims == 2 || dims == 3) {
        return err(0, format!("finite elements need simulation.dimensions = 2 or 3 (got {dims})"));
    }
    let (nodes, elements, groups) = match format {
        Format::Msh => msh(text, dims)?,
        Format::Obj if dims == 3 => {
            return err(
                0,
                "an .obj file gives triangles, for simulation.dimensions = 2 (tetrahedra: a Gmsh .msh file)",
            );
        }
        Format::Obj => obj(text)?,
    };
    if elements.is_empty() {
        let what = if dims == 2 { "triangles" } else { "tetrahedra" };
        return err(0, format!("no {what} in the file"));
    }
    finish(&nodes, elements, &groups, dims)
}

/// Keeps the used nodes (renumbered in file order), checks the plane in 2D, orients and
/// checks every element.
fn finish(
    nodes: &[Node],
    elements: Vec<Element>,
    groups: &[(String, Vec<usize>)],
    dims: usize,
) -> Result<MeshFile, MeshFileError> {
    let mut index = vec![usize::MAX; nodes.len()];
    for e in &elements {
        for &n in &e.nodes {
            if let Some(slot) = index.get_mut(n) {
                *slot = 0;
            }
        }
    }
    let mut out = MeshFile::default();
    for (slot, node) in index.iter_mut().zip(nodes) {
        if *slot == usize::MAX {
            continue;
        }
        if dims == 2 && node.position[2] != 0.0 {
            return err(
                node.line,
                format!(
                    "node {} has z = {}: a 2D sheet must lie in the xy plane (z = 0)",
                    node.number, node.position[2]
                ),
            );
        }
        *slot = out.positions.len();
        out.positions.push(node.position[..dims].to_vec());
        out.numbers.push(node.number);
    }
    for e in elements {
        let mut ids: Vec<usize> = e.nodes.iter().map(|&n| index.get(n).copied().unwrap_or(usize::MAX)).collect();
        for (k, id) in ids.iter().enumerate() {
            if ids[..k].contains(id) {
                return err(e.line, "an element names the same node twice");
            }
        }
        let p = |k: usize| out.positions.get(ids.get(k).copied().unwrap_or(usize::MAX)).map_or(&[][..], |v| v);
        let volume = signed_volume(p(0), p(1), p(2), if dims == 3 { p(3) } else { &[] });
        if !(volume.is_finite() && volume != 0.0) {
            let what = if dims == 2 { "area" } else { "volume" };
            return err(e.line, format!("degenerate element (its {what} is {volume})"));
        }
        if volume < 0.0 {
            ids.swap(dims - 1, dims);
        }
        out.elements.push(ids);
    }
    for (name, members) in groups {
        let mut used: Vec<usize> = members.iter().filter_map(|&n| index.get(n).copied()).collect();
        used.retain(|&n| n != usize::MAX);
        used.sort_unstable();
        used.dedup();
        out.groups.push((name.clone(), used));
    }
    Ok(out)
}

/// Twice the signed area of the triangle `a b c` (2D, `d` empty) or six times the signed
/// volume of the tetrahedron `a b c d` (3D).
fn signed_volume(a: &[f64], b: &[f64], c: &[f64], d: &[f64]) -> f64 {
    let e = |p: &[f64]| -> [f64; 3] { [0, 1, 2].map(|k| p.get(k).unwrap_or(&0.0) - a.get(k).unwrap_or(&0.0)) };
    let (u, v) = (e(b), e(c));
    if d.is_empty() {
        return u[0] * v[1] - u[1] * v[0];
    }
    let w = e(d);
    u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0]) + u[2] * (v[0] * w[1] - v[1] * w[0])
}

/// A text's lines with their 1-based numbers, comments and blank lines kept.
struct Lines<'a> {
    inner: std::iter::Enumerate<std::str::Lines<'a>>,
}

impl<'a> Lines<'a> {
    fn new(text: &'a str) -> Self {
        Self { inner: text.lines().enumerate() }
    }

    /// The line `$End{name}` that closes section `name`.
    fn end(&mut self, name: &str) -> Result<(), MeshFileError> {
        let end = format!("$End{name}");
        let (line, l) = self.next(&end)?;
        if l == end { Ok(()) } else { err(line, format!("expected {end}, found \"{l}\"")) }
    }

    /// The next line and its number; the end of the file is an error naming `what` was due.
    fn next(&mut self, what: &str) -> Result<(usize, &'a str), MeshFileError> {
        match self.inner.next() {
            Some((i, l)) => Ok((i + 1, l.trim())),
            None => err(0, format!("the file ends before {what}")),
        }
    }
}

/// The whitespace-separated numbers of a line.
fn numbers<T: std::str::FromStr>(line: usize, text: &str, what: &str) -> Result<Vec<T>, MeshFileError> {
    text.split_whitespace()
        .map(|w| w.parse().or_else(|_| err(line, format!("{what}: \"{w}\" is not a valid number"))))
        .collect()
}

/// Exactly `n` numbers (at least `n` with `more`).
fn fields<T: std::str::FromStr>(
    line: usize,
    text: &str,
    n: usize,
    more: bool,
    what: &str,
) -> Result<Vec<T>, MeshFileError> {
    let v = numbers(line, text, what)?;
    if v.len() == n || (more && v.len() > n) {
        Ok(v)
    } else {
        let count = if more { format!("at least {n}") } else { n.to_string() };
        err(line, format!("{what}: expected {count} numbers, found {}", v.len()))
    }
}

/// A count from a file, refused above what a file of this size can hold.
fn count(line: usize, value: u64, text: &str, what: &str) -> Result<usize, MeshFileError> {
    match usize::try_from(value) {
        Ok(n) if n <= text.len() => Ok(n),
        _ => err(line, format!("{what} {value} is more than the file can hold")),
    }
}

/// Gmsh 4.1 ASCII: `$MeshFormat`, `$Nodes`, `$Elements`; other sections are skipped.
fn msh(text: &str, dims: usize) -> Result<Parts, MeshFileError> {
    let mut lines = Lines::new(text);
    let mut nodes: Option<Vec<Node>> = None;
    let mut elements: Option<MshElements> = None;
    let mut names: Vec<(u64, i64, String)> = Vec::new();
    let mut entities: HashMap<(u64, i64), Vec<i64>> = HashMap::new();
    let mut format = false;
    while let Some((i, l)) = lines.inner.next() {
        let (line, l) = (i + 1, l.trim());
        if l.is_empty() {
            continue;
        }
        let Some(name) = l.strip_prefix('$') else {
            return err(line, format!("expected a section such as $Nodes, found \"{l}\""));
        };
        if !format && name != "MeshFormat" {
            return err(line, "not a Gmsh mesh: the file must begin with $MeshFormat");
        }
        match name {
            "MeshFormat" => {
                let (line, l) = lines.next("the format line")?;
                let words: Vec<&str> = l.split_whitespace().collect();
                let (version, kind) = (words.first().copied().unwrap_or(""), words.get(1).copied().unwrap_or(""));
                if version != "4.1" {
                    return err(
                        line,
                        format!(
                            "Gmsh format version {version}: only version 4.1 ASCII is read (in Gmsh, export as \
                             \"Version 4 ASCII\", or `gmsh -save -format msh41`)"
                        ),
                    );
                }
                if kind != "0" {
                    return err(line, "a binary Gmsh file: only ASCII is read (save without Mesh.Binary)");
                }
                format = true;
            }
            "Nodes" => {
                if nodes.is_some() {
                    return err(line, "a second $Nodes section");
                }
                nodes = Some(msh_nodes(text, &mut lines)?);
                continue;
            }
            "Elements" => {
                if elements.is_some() {
                    return err(line, "a second $Elements section");
                }
                elements = Some(msh_elements(text, &mut lines, dims)?);
                continue;
            }
            "PhysicalNames" => {
                names = msh_names(text, &mut lines)?;
                continue;
            }
            "Entities" => {
                entities = msh_entities(text, &mut lines)?;
                continue;
            }
            _ => {}
        }
        let end = format!("$End{name}");
        loop {
            let (_, l) = lines.next(&format!("{end} (the section ${name} begins at line {line})"))?;
            if l == end {
                break;
            }
        }
    }
    let nodes = nodes.ok_or(MeshFileError { line: 0, message: "no $Nodes section".into() })?;
    let (raw, blocks) = elements.ok_or(MeshFileError { line: 0, message: "no $Elements section".into() })?;
    let mut index = HashMap::with_capacity(nodes.len());
    for (k, n) in nodes.iter().enumerate() {
        if index.insert(n.number, k).is_some() {
            return err(n.line, format!("node tag {} appears twice", n.number));
        }
    }
    let mut out = Vec::with_capacity(raw.len());
    for (line, tags) in raw {
        let mut ids = Vec::with_capacity(tags.len());
        for t in tags {
            let Some(&k) = index.get(&t) else {
                return err(line, format!("the element names node {t}, not in $Nodes"));
            };
            ids.push(k);
        }
        out.push(Element { nodes: ids, line });
    }
    let mut groups = Vec::with_capacity(names.len());
    for (dim, tag, name) in names {
        let mut members = Vec::new();
        for ((block_dim, entity), tags) in &blocks {
            let physical = entities.get(&(*block_dim, *entity)).map_or(&[][..], |p| &p[..]);
            if *block_dim == dim && physical.iter().any(|p| p.abs() == tag) {
                members.extend(tags.iter().filter_map(|t| index.get(t).copied()));
            }
        }
        groups.push((name, members));
    }
    Ok((nodes, out, groups))
}

/// `$PhysicalNames` (after its opening line) to its end: dimension, tag and name of each.
fn msh_names(text: &str, lines: &mut Lines<'_>) -> Result<Vec<(u64, i64, String)>, MeshFileError> {
    let (line, l) = lines.next("the number of physical names")?;
    let n = count(line, fields::<u64>(line, l, 1, false, "number of physical names")?[0], text, "a name count")?;
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        let (line, l) = lines.next("a physical name")?;
        let mut words = l.splitn(3, char::is_whitespace);
        let (dim, tag, name) = (words.next().unwrap_or(""), words.next().unwrap_or(""), words.next().unwrap_or(""));
        let name = name.trim();
        let (Ok(dim), Ok(tag), Some(name)) =
            (dim.parse(), tag.parse(), name.strip_prefix('"').and_then(|n| n.strip_suffix('"')))
        else {
            return err(line, "physical name: expected dimension, tag and \"name\"");
        };
        out.push((dim, tag, name.to_owned()));
    }
    lines.end("PhysicalNames")?;
    Ok(out)
}

/// `$Entities` (after its opening line) to its end: the physical tags of each entity, by
/// dimension and tag.
fn msh_entities(text: &str, lines: &mut Lines<'_>) -> Result<HashMap<(u64, i64), Vec<i64>>, MeshFileError> {
    let (line, l) = lines.next("the $Entities header")?;
    let header: Vec<u64> = fields(line, l, 4, false, "$Entities header (numPoints numCurves numSurfaces numVolumes)")?;
    let mut out = HashMap::new();
    for (dim, &n) in (0u64..).zip(&header) {
        // a point: tag x y z; a curve, surface or volume: tag and a bounding box
        let skip = if dim == 0 { 4 } else { 7 };
        for _ in 0..count(line, n, text, "an entity count")? {
            let (line, l) = lines.next("an entity")?;
            let v: Vec<f64> = fields(line, l, skip + 1, true, "entity")?;
            let physical = v.get(skip).copied().unwrap_or(0.0);
            let tags = v.get(skip + 1..).unwrap_or(&[]);
            if !(physical >= 0.0 && physical <= tags.len() as f64 && physical.fract() == 0.0) {
                return err(
                    line,
                    format!("entity: {physical} physical tags is not a count of the numbers that follow"),
                );
            }
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let physical: Vec<i64> = tags.iter().take(physical as usize).map(|&t| t as i64).collect();
            out.insert((dim, v[0] as i64), physical);
        }
    }
    lines.end("Entities")?;
    Ok(out)
}

/// `$Elements` as read: the node tags and line of each element kept, and for every block
/// (entity dimension and tag) the node tags of its elements.
type MshElements = (Vec<(usize, Vec<u64>)>, Vec<((u64, i64), Vec<u64>)>);

/// `$Nodes` (after its opening line) to `$EndNodes`.
fn msh_nodes(text: &str, lines: &mut Lines<'_>) -> Result<Vec<Node>, MeshFileError> {
    let (line, l) = lines.next("the $Nodes header")?;
    let header: Vec<u64> = fields(line, l, 4, false, "$Nodes header (numEntityBlocks numNodes minNodeTag maxNodeTag)")?;
    let blocks = count(line, header[0], text, "a block count")?;
    let mut nodes = Vec::with_capacity(count(line, header[1], text, "a node count")?);
    for _ in 0..blocks {
        let (line, l) = lines.next("a node block")?;
        let b: Vec<u64> =
            fields(line, l, 4, false, "node block header (entityDim entityTag parametric numNodesInBlock)")?;
        let n = count(line, b[3], text, "a node count")?;
        let first = nodes.len();
        for _ in 0..n {
            let (line, l) = lines.next("a node tag")?;
            let tag: Vec<u64> = fields(line, l, 1, false, "node tag")?;
            nodes.push(Node { number: tag[0], position: [0.0; 3], line });
        }
        for node in nodes.iter_mut().skip(first) {
            let (line, l) = lines.next("a node's coordinates")?;
            let x: Vec<f64> = fields(line, l, 3, b[2] != 0, "node coordinates (x y z)")?;
            if let Some(bad) = x.iter().take(3).find(|c| !c.is_finite()) {
                return err(line, format!("node coordinates must be finite (got {bad})"));
            }
            node.position = [x[0], x[1], x[2]];
            node.line = line;
        }
    }
    if nodes.len() as u64 != header[1] {
        return err(line, format!("$Nodes says {} nodes, its blocks hold {}", header[1], nodes.len()));
    }
    lines.end("Nodes")?;
    Ok(nodes)
}

/// The name of a Gmsh element type, and its node count, for the types a mesh of triangles or
/// tetrahedra may also hold.
fn element_type(t: u64) -> (&'static str, usize) {
    match t {
        1 => ("2-node line", 2),
        2 => ("3-node triangle", 3),
        3 => ("4-node quadrangle", 4),
        4 => ("4-node tetrahedron", 4),
        5 => ("8-node hexahedron", 8),
        6 => ("6-node prism", 6),
        7 => ("5-node pyramid", 5),
        8 => ("3-node second-order line", 3),
        9 => ("6-node second-order triangle", 6),
        10 => ("9-node second-order quadrangle", 9),
        11 => ("10-node second-order tetrahedron", 10),
        15 => ("1-node point", 1),
        16 => ("8-node second-order quadrangle", 8),
        _ => ("element", 0),
    }
}

/// `$Elements` (after its opening line) to `$EndElements`: the node tags and line of each
/// element of dimension `dims`.
fn msh_elements(text: &str, lines: &mut Lines<'_>, dims: usize) -> Result<MshElements, MeshFileError> {
    let (line, l) = lines.next("the $Elements header")?;
    let header: Vec<u64> =
        fields(line, l, 4, false, "$Elements header (numEntityBlocks numElements minElementTag maxElementTag)")?;
    let blocks = count(line, header[0], text, "a block count")?;
    let mut total = 0u64;
    let mut out = Vec::new();
    let mut by_block = Vec::new();
    let (wanted, shape) = if dims == 2 { (2, "3-node triangles (type 2)") } else { (4, "4-node tetrahedra (type 4)") };
    for _ in 0..blocks {
        let (line, l) = lines.next("an element block")?;
        let b: Vec<u64> =
            fields(line, l, 4, false, "element block header (entityDim entityTag elementType numElementsInBlock)")?;
        let n = count(line, b[3], text, "an element count")?;
        total += b[3];
        let keep = b[0] == dims as u64;
        if keep && b[2] != wanted {
            let (name, _) = element_type(b[2]);
            return err(
                line,
                format!(
                    "{name}s (element type {}) in a {dims}D entity: only {shape} are read (mesh with first-order \
                     {})",
                    b[2],
                    if dims == 2 { "triangles, without recombination" } else { "tetrahedra" }
                ),
            );
        }
        let nodes = element_type(b[2]).1;
        let mut tags = Vec::new();
        for _ in 0..n {
            let (line, l) = lines.next("an element")?;
            let v: Vec<u64> = fields(line, l, 1 + nodes.max(1), nodes == 0, "element (tag and node tags)")?;
            tags.extend_from_slice(&v[1..]);
            if keep {
                out.push((line, v[1..].to_vec()));
            }
        }
        by_block.push(((b[0], i64::try_from(b[1]).unwrap_or(i64::MAX)), tags));
    }
    if total != header[1] {
        return err(line, format!("$Elements says {} elements, its blocks hold {total}", header[1]));
    }
    lines.end("Elements")?;
    Ok((out, by_block))
}

/// Wavefront OBJ: `v x y [z]` vertices and `f` faces (`i`, `i/t`, `i//n`, `i/t/n`; negative
/// indices count back from the last vertex); other statements are skipped.
fn obj(text: &str) -> Result<Parts, MeshFileError> {
    let mut nodes = Vec::new();
    let mut elements = Vec::new();
    for (i, l) in text.lines().enumerate() {
        let line = i + 1;
        let l = l.split('#').next().unwrap_or("").trim();
        let mut words = l.split_whitespace();
        match words.next() {
            Some("v") => {
                let x: Vec<f64> = numbers(line, &l[1..], "vertex")?;
                if !(2..=4).contains(&x.len()) {
                    return err(line, format!("vertex: expected x y z, found {} numbers", x.len()));
                }
                if let Some(bad) = x.iter().find(|c| !c.is_finite()) {
                    return err(line, format!("vertex coordinates must be finite (got {bad})"));
                }
                let number = nodes.len() as u64 + 1;
                nodes.push(Node { number, position: [x[0], x[1], x.get(2).copied().unwrap_or(0.0)], line });
            }
            Some("f") => {
                let mut ids = Vec::new();
                for w in words {
                    let v = w.split('/').next().unwrap_or("");
                    let Ok(k) = v.parse::<i64>() else {
                        return err(line, format!("face: \"{w}\" does not begin with a vertex number"));
                    };
                    let n = nodes.len() as i64;
                    let index = if k > 0 { k - 1 } else { n + k };
                    if k == 0 || !(0..n).contains(&index) {
                        return err(line, format!("face: vertex {k} is not defined above (there are {n})"));
                    }
                    ids.push(index as usize);
                }
                if ids.len() < 3 {
                    return err(line, format!("face: a face needs at least 3 vertices, found {}", ids.len()));
                }
                for k in 1..ids.len() - 1 {
                    elements.push(Element { nodes: vec![ids[0], ids[k], ids[k + 1]], line });
                }
            }
            _ => {}
        }
    }
    Ok((nodes, elements, Vec::new()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit square of two triangles in Gmsh 4.1, the second one clockwise, with a line
    /// element and a point entity as Gmsh writes them.
    const SQUARE: &str = "$MeshFormat
4.1 0 8
$EndMeshFormat
$PhysicalNames
1
2 1 \"sheet\"
$EndPhysicalNames
$Nodes
2 5 1 5
0 1 0 1
5
0.5 0.5 0
2 1 0 4
1
2
3
4
0 0 0
1 0 0
1 1 0
0 1 0
$EndNodes
$Elements
2 3 1 3
1 1 1 1
1 1 2
2 1 2 2
2 1 2 3
3 1 4 3
$EndElements
";

    #[test]
    fn reads_gmsh_triangles_and_orients_them() {
        let m = read(SQUARE, Format::Msh, 2).unwrap();
        // node 5 (tag 5) is used by no triangle and is left out
        assert_eq!(m.numbers, vec![1, 2, 3, 4]);
        assert_eq!(m.positions, vec![vec![0.0, 0.0], vec![1.0, 0.0], vec![1.0, 1.0], vec![0.0, 1.0]]);
        assert_eq!(m.elements, vec![vec![0, 1, 2], vec![0, 2, 3]]);
        assert_eq!(m.particle(3), Some(2));
    }

    #[test]
    fn gmsh_errors_name_the_line() {
        let e = |text: &str| read(text, Format::Msh, 2).unwrap_err();
        assert_eq!(e(&SQUARE.replace("4.1 0 8", "2.2 0 8")).line, 2);
        assert!(e(&SQUARE.replace("4.1 0 8", "2.2 0 8")).message.contains("only version 4.1 ASCII"));
        assert_eq!(e(&SQUARE.replace("4.1 0 8", "4.1 1 8")).line, 2);
        let off = e(&SQUARE.replace("1 1 0\n0 1 0", "1 1 0.5\n0 1 0"));
        assert_eq!((off.line, off.message.contains("node 3 has z = 0.5")), (20, true));
        let missing = e(&SQUARE.replace("3 1 4 3", "3 1 4 9"));
        assert_eq!((missing.line, missing.message.contains("node 9")), (29, true));
        let degenerate = e(&SQUARE.replace("3 1 4 3", "3 1 3 5"));
        assert_eq!(degenerate.line, 29);
        assert!(degenerate.message.contains("degenerate"), "{}", degenerate.message);
        let quads = e(&SQUARE.replace("2 1 2 2", "2 1 3 2"));
        assert_eq!((quads.line, quads.message.contains("4-node quadrangles")), (27, true));
        assert_eq!(e(&SQUARE.replace("0 1 0\n$EndNodes", "0 x 0\n$EndNodes")).line, 21);
        let short = e(&SQUARE[..SQUARE.find("3 1 4 3").unwrap()]);
        assert_eq!((short.line, short.message.contains("ends before an element")), (0, true));
        assert_eq!(e(&SQUARE.replace("2 3 1 3", "2 4 1 3")).line, 24);
        assert_eq!(e("$Nodes\n").line, 1);
        assert!(
            e(&SQUARE.replace("2 1 2 2\n2 1 2 3\n3 1 4 3", "1 2 1 2\n2 2 3\n3 4 3")).message.contains("no triangles")
        );
    }

    /// Every prefix of the file, and the file with any one character replaced by each of a
    /// few, reads or is refused with a line inside the text (never a panic).
    #[test]
    fn damaged_files_are_refused_at_a_line_of_theirs() {
        let lines = SQUARE.lines().count();
        let check = |text: &str| {
            for format in [Format::Msh, Format::Obj] {
                if let Err(e) = read(text, format, 2) {
                    assert!(e.line <= lines, "{e}");
                }
            }
        };
        for end in 0..SQUARE.len() {
            check(&SQUARE[..end]);
        }
        for at in 0..SQUARE.len() {
            for c in ["9", "-", " ", "\n", "x", "$"] {
                check(&format!("{}{c}{}", &SQUARE[..at], &SQUARE[at + 1..]));
            }
        }
    }

    #[test]
    fn reads_gmsh_tetrahedra_and_skips_their_surface() {
        let text = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Entities\n0 0 0 1\n1 0 0 0 1 1 1 0 0\n$EndEntities\n\
                    $Nodes\n1 4 10 13\n3 1 0 4\n10\n11\n12\n13\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n$EndNodes\n\
                    $Elements\n2 2 1 2\n2 1 2 1\n1 10 11 12\n3 1 4 1\n2 10 12 11 13\n$EndElements\n";
        let m = read(text, Format::Msh, 3).unwrap();
        assert_eq!(m.numbers, vec![10, 11, 12, 13]);
        // given with negative volume: the last two nodes swapped
        assert_eq!(m.elements, vec![vec![0, 2, 3, 1]]);
        assert!(signed_volume(&m.positions[0], &m.positions[2], &m.positions[3], &m.positions[1]) > 0.0);
        // in 2D the surface triangle is the mesh
        assert_eq!(read(text, Format::Msh, 2).unwrap().elements, vec![vec![0, 1, 2]]);
    }

    #[test]
    fn reads_obj_sheets() {
        let text = "# a quad and a triangle\nmtllib x.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\n\
                    vn 0 0 1\nf 1//1 2//1 3//1 4//1\nf -4 -1 -3\n";
        let m = read(text, Format::Obj, 2).unwrap();
        assert_eq!(m.elements, vec![vec![0, 1, 2], vec![0, 2, 3], vec![1, 4, 2]]);
        assert_eq!(m.numbers, vec![1, 2, 3, 4, 5]);
        let e = |t: &str| read(t, Format::Obj, 2).unwrap_err();
        assert_eq!(e("v 0 0 0\nv 1 0 0\nf 1 2 3\n").line, 3);
        assert_eq!(e("v 0 0 0\nv 1 0 1\nv 0 1 0\nf 1 2 3\n").line, 2);
        assert_eq!(e("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n").line, 4);
        assert_eq!(e("v 0 zero 0\n").line, 1);
        assert!(read(text, Format::Obj, 3).unwrap_err().message.contains("Gmsh"));
        assert_eq!(Format::of("a/b.OBJ"), Some(Format::Obj));
        assert_eq!(Format::of("mesh.vtk"), None);
    }
}
