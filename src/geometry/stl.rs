//! STL files (binary or ASCII, metres) read into their vertices: all a convex hull needs.

use std::path::Path;

/// Why a mesh file was refused: the file and what was wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("mesh {file}: {message}")]
pub struct MeshError {
    /// The file (or the embedded name).
    pub file: String,
    /// What was wrong and what is accepted.
    pub message: String,
}

const ACCEPTED: &str = "accepted: a binary STL (80-byte header, triangle count, 50 bytes a triangle) or an ASCII STL (`solid` ... `facet` ... `vertex x y z` ... `endsolid`), in metres, with at least 4 vertices not in one plane";

/// Reads an STL file into its vertices.
pub fn read_stl_file(path: &Path) -> Result<Vec<[f64; 3]>, MeshError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| MeshError {
        file: file.clone(),
        message: format!("cannot read it: {e}"),
    })?;
    parse_stl(&bytes, &file)
}

/// Parses STL bytes (binary or ASCII) into the vertices of its triangles; `file` names the
/// source in errors.
pub fn parse_stl(bytes: &[u8], file: &str) -> Result<Vec<[f64; 3]>, MeshError> {
    let err = |m: String| MeshError {
        file: file.to_string(),
        message: format!("{m}; {ACCEPTED}"),
    };
    let points = if bytes.len() >= 84
        && bytes.len()
            == 84 + 50 * u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize
    {
        let n = (bytes.len() - 84) / 50;
        let mut points = Vec::with_capacity(3 * n);
        for t in 0..n {
            let tri = &bytes[84 + 50 * t..];
            for v in 0..3 {
                let at = 12 + 12 * v;
                let f = |k: usize| {
                    let o = at + 4 * k;
                    f32::from_le_bytes([tri[o], tri[o + 1], tri[o + 2], tri[o + 3]]) as f64
                };
                points.push([f(0), f(1), f(2)]);
            }
        }
        points
    } else {
        let text = std::str::from_utf8(bytes)
            .map_err(|_| err("it is neither a binary STL (its size does not match its triangle count) nor ASCII text".into()))?;
        if !text.trim_start().starts_with("solid") {
            return Err(err("it is neither a binary STL (its size does not match its triangle count) nor an ASCII STL (it does not start with `solid`)".into()));
        }
        let mut points = Vec::new();
        for (n, line) in text.lines().enumerate() {
            let mut words = line.split_whitespace();
            if words.next() != Some("vertex") {
                continue;
            }
            let xyz: Vec<f64> = words.filter_map(|w| w.parse().ok()).collect();
            if xyz.len() != 3 {
                return Err(err(format!("line {}: a vertex needs three numbers", n + 1)));
            }
            points.push([xyz[0], xyz[1], xyz[2]]);
        }
        points
    };
    if let Some(p) = points.iter().find(|p| !p.iter().all(|x| x.is_finite())) {
        return Err(err(format!("a vertex {p:?} is not finite")));
    }
    if points.len() < 4 {
        return Err(err(format!("it has {} vertices", points.len())));
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ascii_and_binary_give_the_same_vertices() {
        let ascii = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nfacet normal 0 0 1\nouter loop\nvertex 0 0 1\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n";
        let a = parse_stl(ascii.as_bytes(), "a.stl").unwrap();
        let mut bin = vec![0u8; 80];
        bin.extend(2u32.to_le_bytes());
        for tri in a.chunks(3) {
            bin.extend([0u8; 12]);
            for v in tri {
                for x in v {
                    bin.extend((*x as f32).to_le_bytes());
                }
            }
            bin.extend([0u8; 2]);
        }
        assert_eq!(parse_stl(&bin, "b.stl").unwrap(), a);
    }

    #[test]
    fn garbage_is_refused_naming_the_file() {
        let e = parse_stl(b"hello world", "x.stl").unwrap_err();
        assert!(
            e.to_string().contains("x.stl") && e.to_string().contains("binary STL"),
            "{e}"
        );
        let e = parse_stl(b"solid x\nvertex 1 2\nendsolid", "y.stl").unwrap_err();
        assert!(e.to_string().contains("line 2"), "{e}");
    }
}
