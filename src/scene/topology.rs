//! Triangle strips and fans as triangle lists (glTF 2.0, 3.7.2.1 "Topology types").

use gltf::mesh::Mode;

/// `indices` of a primitive drawn as `mode` as a triangle list in the same winding, without
/// the degenerate triangles strips use to restart; `None` for points and lines.
pub fn triangle_list(mode: Mode, indices: &[u32]) -> Option<Vec<u32>> {
    let triangles: Vec<[u32; 3]> = match mode {
        Mode::Triangles => return Some(indices.to_vec()),
        // Triangle i is (v_i, v_{i+1+i%2}, v_{i+2-i%2}): every other one flipped to keep the
        // winding.
        Mode::TriangleStrip => indices
            .windows(3)
            .enumerate()
            .map(|(i, w)| {
                if i % 2 == 0 {
                    [w[0], w[1], w[2]]
                } else {
                    [w[0], w[2], w[1]]
                }
            })
            .collect(),
        // Triangle i is (v_{i+1}, v_{i+2}, v_0).
        Mode::TriangleFan => indices
            .get(1..)
            .unwrap_or_default()
            .windows(2)
            .map(|w| [w[0], w[1], indices[0]])
            .collect(),
        Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip => return None,
    };
    Some(
        triangles
            .into_iter()
            .filter(|[a, b, c]| a != b && b != c && a != c)
            .flatten()
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_alternate_their_winding() {
        let list = triangle_list(Mode::TriangleStrip, &[0, 1, 2, 3, 4]).unwrap();
        assert_eq!(list, [0, 1, 2, 1, 3, 2, 2, 3, 4]);
    }

    #[test]
    fn fans_turn_about_the_first_vertex() {
        let list = triangle_list(Mode::TriangleFan, &[0, 1, 2, 3]).unwrap();
        assert_eq!(list, [1, 2, 0, 2, 3, 0]);
    }

    #[test]
    fn degenerate_restarts_vanish_and_short_inputs_give_nothing() {
        let list = triangle_list(Mode::TriangleStrip, &[0, 1, 2, 2, 3, 4, 5]).unwrap();
        assert!(list
            .chunks(3)
            .all(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2]));
        assert_eq!(list.len() % 3, 0);
        assert!(triangle_list(Mode::TriangleFan, &[0, 1])
            .unwrap()
            .is_empty());
        assert!(triangle_list(Mode::TriangleStrip, &[]).unwrap().is_empty());
        assert!(triangle_list(Mode::Lines, &[0, 1]).is_none());
        assert_eq!(
            triangle_list(Mode::Triangles, &[0, 1, 2]).unwrap(),
            [0, 1, 2]
        );
    }
}
