//! Word vectors for target classes: the agent is told *what* to find as an embedding of the
//! class's plain words.
//!
//! The paper uses 300-d GloVe. GloVe cannot be shipped here, so the built-in table holds real
//! pretrained sentence embeddings from all-MiniLM-L6-v2 (384-d, mean pooling + L2 norm),
//! computed offline by `scripts/word_vectors.sh` and committed as
//! `data/word_vectors_minilm.json`. Users who have GloVe can load its text file with
//! [`WordVectors::from_glove_text`]. Nothing here touches files, so it works in wasm.

use crate::catalog::ObjectClass;
use serde::Deserialize;
use std::collections::HashMap;

/// One vector per [`ObjectClass`], all of the same dimension, indexed by `ObjectClass::id()`.
#[derive(Clone, Debug, PartialEq)]
pub struct WordVectors {
    id: String,
    dim: usize,
    by_class: Vec<Vec<f32>>,
}

/// The on-disk form written by `scripts/word_vectors.py`.
#[derive(Deserialize)]
struct Table {
    id: String,
    dim: usize,
    classes: Vec<String>,
    vectors: Vec<Vec<f64>>,
}

impl WordVectors {
    /// The committed all-MiniLM-L6-v2 table (compiled in, so no file access is needed).
    pub fn builtin() -> WordVectors {
        // The table is checked in and validated by the tests below, so failure here is a
        // build defect, not bad user input.
        Self::from_json(include_str!("../../data/word_vectors_minilm.json"))
            .expect("built-in word vector table is invalid")
    }

    /// Parses a table in the `word_vectors_minilm.json` format:
    /// `{"id", "dim", "classes": [name...], "vectors": [[f...]...]}`. Every class of
    /// [`ObjectClass::ALL`] must be present (by `ObjectClass::name()`); classes the catalog
    /// does not know are ignored, so a table may cover more than this build needs.
    pub fn from_json(text: &str) -> Result<Self, String> {
        let t: Table =
            serde_json::from_str(text).map_err(|e| format!("word vector table: bad JSON: {e}"))?;
        if t.dim == 0 {
            return Err("word vector table has dim 0".into());
        }
        if t.classes.len() != t.vectors.len() {
            return Err(format!(
                "word vector table has {} classes but {} vectors",
                t.classes.len(),
                t.vectors.len()
            ));
        }
        let mut by_class: Vec<Option<Vec<f32>>> = vec![None; ObjectClass::count()];
        for (name, v) in t.classes.iter().zip(&t.vectors) {
            let Some(class) = ObjectClass::ALL.iter().copied().find(|c| c.name() == name) else {
                continue;
            };
            if by_class[class.id()].is_some() {
                return Err(format!("word vector table lists class '{name}' twice"));
            }
            if v.len() != t.dim {
                return Err(format!(
                    "word vector table: class '{name}' has {} values, expected dim {}",
                    v.len(),
                    t.dim
                ));
            }
            let v: Vec<f32> = v.iter().map(|&x| x as f32).collect();
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(format!(
                    "word vector table: class '{name}' has a non-finite value at index {i}"
                ));
            }
            by_class[class.id()] = Some(v);
        }
        let by_class = ObjectClass::ALL
            .iter()
            .map(|c| {
                by_class[c.id()]
                    .take()
                    .ok_or_else(|| format!("word vector table lacks class '{}'", c.name()))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(WordVectors {
            id: t.id,
            dim: t.dim,
            by_class,
        })
    }

    /// Reads a GloVe text file (`word v1 v2 ... vD` per line; blank lines skipped), as the
    /// paper's embedding. A class's vector is the mean of the vectors of its words
    /// (`ObjectClass::words()` split on spaces, lower-cased), so "counter top" is the mean of
    /// "counter" and "top"; words absent from the file are left out of the mean, and a class
    /// with none of its words is an error. File words are matched lower-cased, first
    /// occurrence wins (cased files such as GloVe 840B list the common form first). Vectors
    /// are not normalised, as in the paper. Every line must have the dimension of the first.
    pub fn from_glove_text(text: &str, id: &str) -> Result<Self, String> {
        // Only the words the classes need are kept: a GloVe file has ~400k lines.
        let mut wanted: HashMap<String, Option<Vec<f32>>> = HashMap::new();
        for c in ObjectClass::ALL {
            for w in c.words().split_whitespace() {
                wanted.insert(w.to_lowercase(), None);
            }
        }
        let mut dim: Option<usize> = None;
        for (i, line) in text.lines().enumerate() {
            let lineno = i + 1;
            let mut fields = line.split_whitespace();
            let Some(word) = fields.next() else {
                continue;
            };
            let values: Vec<&str> = fields.collect();
            if values.is_empty() {
                return Err(format!(
                    "GloVe '{id}' line {lineno}: word '{word}' has no values"
                ));
            }
            match dim {
                None => dim = Some(values.len()),
                Some(d) if d != values.len() => {
                    return Err(format!(
                        "GloVe '{id}' line {lineno}: {} values, but earlier lines have {d}",
                        values.len()
                    ));
                }
                Some(_) => {}
            }
            let key = word.to_lowercase();
            if let Some(slot @ None) = wanted.get_mut(&key) {
                let mut v = Vec::with_capacity(values.len());
                for s in values {
                    match s.parse::<f32>() {
                        Ok(x) if x.is_finite() => v.push(x),
                        _ => {
                            return Err(format!(
                                "GloVe '{id}' line {lineno}: bad value '{s}' for word '{word}'"
                            ))
                        }
                    }
                }
                *slot = Some(v);
            }
        }
        let Some(dim) = dim else {
            return Err(format!("GloVe '{id}' has no vectors"));
        };
        let mut by_class = Vec::with_capacity(ObjectClass::count());
        let mut failures = Vec::new();
        for c in ObjectClass::ALL {
            let words: Vec<String> = c
                .words()
                .split_whitespace()
                .map(str::to_lowercase)
                .collect();
            let mut sum = vec![0f32; dim];
            let mut n = 0usize;
            for w in &words {
                if let Some(Some(v)) = wanted.get(w) {
                    sum.iter_mut().zip(v).for_each(|(s, x)| *s += x);
                    n += 1;
                }
            }
            if n == 0 {
                let missing: Vec<String> = words.iter().map(|w| format!("'{w}'")).collect();
                failures.push(format!("'{}' (missing {})", c.name(), missing.join(", ")));
                continue;
            }
            sum.iter_mut().for_each(|s| *s /= n as f32);
            by_class.push(sum);
        }
        if !failures.is_empty() {
            return Err(format!(
                "GloVe '{id}' has none of the words of class {}",
                failures.join("; class ")
            ));
        }
        Ok(WordVectors {
            id: id.to_string(),
            dim,
            by_class,
        })
    }

    /// The embedding of `class` (length [`dim`](Self::dim)).
    pub fn vector(&self, class: ObjectClass) -> &[f32] {
        &self.by_class[class.id()]
    }

    /// Dimension of every vector.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Which embedding this is, e.g. "all-MiniLM-L6-v2".
    pub fn id(&self) -> &str {
        &self.id
    }

    /// The same table with every class given the next class's vector in catalogue order (the
    /// last the first's): an agent told its target through it is always told another class.
    /// A control for how much of an agent's Success its target's word vector earns.
    pub fn shifted_by_one_class(&self) -> WordVectors {
        let mut by_class = self.by_class.clone();
        by_class.rotate_left(1);
        WordVectors {
            id: self.id.clone(),
            dim: self.dim,
            by_class,
        }
    }
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;
    use crate::catalog::ObjectClass::*;

    fn cosine(a: &[f32], b: &[f32]) -> f32 {
        let dot: f32 = a.iter().zip(b).map(|(x, y)| x * y).sum();
        let na: f32 = a.iter().map(|x| x * x).sum::<f32>().sqrt();
        let nb: f32 = b.iter().map(|x| x * x).sum::<f32>().sqrt();
        dot / (na * nb)
    }

    /// The control table tells every class the next one's vector: never its own, each
    /// vector once.
    #[test]
    fn the_shifted_table_tells_each_class_the_next_ones_vector() {
        let wv = WordVectors::builtin();
        let shifted = wv.shifted_by_one_class();
        let all = ObjectClass::ALL;
        assert!(all.iter().enumerate().all(|(i, c)| c.id() == i));
        for (i, &c) in all.iter().enumerate() {
            let next = all[(i + 1) % all.len()];
            assert_eq!(shifted.vector(c), wv.vector(next), "{}", c.name());
            assert!(
                cosine(shifted.vector(c), wv.vector(c)) < 0.999,
                "{}",
                c.name()
            );
        }
        assert_eq!((shifted.id(), shifted.dim()), (wv.id(), wv.dim()));
    }

    #[test]
    fn builtin_table_is_complete_and_unit_norm() {
        let wv = WordVectors::builtin();
        assert_eq!(wv.id(), "all-MiniLM-L6-v2");
        assert_eq!(wv.dim(), 384);
        for &c in ObjectClass::ALL {
            let v = wv.vector(c);
            assert_eq!(v.len(), 384, "{}", c.name());
            let norm = v.iter().map(|x| x * x).sum::<f32>().sqrt();
            assert!((norm - 1.0).abs() < 1e-3, "{}: norm {norm}", c.name());
        }
    }

    /// A real embedding, not noise: kitchen appliances sit together.
    #[test]
    fn builtin_toaster_is_closer_to_microwave_than_pillow() {
        let wv = WordVectors::builtin();
        let tm = cosine(wv.vector(Toaster), wv.vector(Microwave));
        let tp = cosine(wv.vector(Toaster), wv.vector(Pillow));
        assert!(tm > tp, "toaster-microwave {tm} vs toaster-pillow {tp}");
    }

    #[test]
    fn from_json_names_missing_class_and_bad_dims() {
        let json = r#"{"id":"t","dim":2,"classes":["Floor"],"vectors":[[1,0]]}"#;
        let err = WordVectors::from_json(json).unwrap_err();
        assert!(err.contains("lacks class 'Wall'"), "{err}");

        let json = r#"{"id":"t","dim":2,"classes":["Floor"],"vectors":[[1,0,0]]}"#;
        let err = WordVectors::from_json(json).unwrap_err();
        assert!(err.contains("'Floor'") && err.contains("3 values"), "{err}");

        let json = r#"{"id":"t","dim":2,"classes":["Floor"],"vectors":[[1e39,0]]}"#;
        let err = WordVectors::from_json(json).unwrap_err();
        assert!(err.contains("non-finite"), "{err}");

        let json = r#"{"id":"t","dim":2,"classes":["Floor","Wall"],"vectors":[[1,0]]}"#;
        assert!(WordVectors::from_json(json).is_err());
        assert!(WordVectors::from_json("not json").is_err());
    }

    /// Every distinct class word, lower-cased, in first-seen order.
    fn all_words() -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for c in ObjectClass::ALL {
            for w in c.words().split_whitespace() {
                let w = w.to_lowercase();
                if !out.contains(&w) {
                    out.push(w);
                }
            }
        }
        out
    }

    /// A 3-d GloVe-style text with word i = [i, 2i, -i], skipping `skip`.
    fn glove_text(skip: &[&str]) -> String {
        let mut s = String::from("the 0.5 0.5 0.5\n\n");
        for (i, w) in all_words().iter().enumerate() {
            if skip.contains(&w.as_str()) {
                continue;
            }
            let x = i as f32 + 1.0;
            s += &format!("{w} {x} {} {}\n", 2.0 * x, -x);
        }
        s
    }

    fn word_vec(word: &str) -> Vec<f32> {
        let i = all_words().iter().position(|w| w == word).unwrap();
        let x = i as f32 + 1.0;
        vec![x, 2.0 * x, -x]
    }

    #[test]
    fn glove_averages_multi_word_classes() {
        let path =
            std::env::temp_dir().join(format!("spatial_nav_words_test_{}.txt", std::process::id()));
        std::fs::write(&path, glove_text(&[])).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let _ = std::fs::remove_file(&path);

        let wv = WordVectors::from_glove_text(&text, "toy").unwrap();
        assert_eq!(wv.dim(), 3);
        assert_eq!(wv.id(), "toy");
        assert_eq!(wv.vector(Toaster), word_vec("toaster").as_slice());
        let (c, t) = (word_vec("counter"), word_vec("top"));
        let mean: Vec<f32> = c.iter().zip(&t).map(|(a, b)| (a + b) / 2.0).collect();
        assert_eq!(wv.vector(CounterTop), mean.as_slice());
    }

    #[test]
    fn glove_partial_words_use_the_present_ones() {
        let wv = WordVectors::from_glove_text(&glove_text(&["top"]), "toy").unwrap();
        assert_eq!(wv.vector(CounterTop), word_vec("counter").as_slice());
    }

    #[test]
    fn glove_missing_words_name_the_class() {
        let err = WordVectors::from_glove_text(&glove_text(&["toaster"]), "toy").unwrap_err();
        assert!(
            err.contains("'Toaster'") && err.contains("'toaster'"),
            "{err}"
        );
        let err = WordVectors::from_glove_text(&glove_text(&["bath", "mat"]), "toy").unwrap_err();
        assert!(err.contains("'BathMat' (missing 'bath', 'mat')"), "{err}");
    }

    #[test]
    fn glove_dimension_mismatch_names_the_line() {
        let mut lines: Vec<String> = glove_text(&[]).lines().map(String::from).collect();
        lines.insert(4, "oops 1.0 2.0".into()); // becomes line 5
        let err = WordVectors::from_glove_text(&lines.join("\n"), "toy").unwrap_err();
        assert!(err.contains("line 5") && err.contains("2 values"), "{err}");
    }

    #[test]
    fn glove_rejects_empty_and_bad_numbers() {
        assert!(WordVectors::from_glove_text("", "toy").is_err());
        assert!(WordVectors::from_glove_text("\n\n", "toy").is_err());
        let text = glove_text(&[]).replacen("toaster ", "toaster x", 1);
        let err = WordVectors::from_glove_text(&text, "toy").unwrap_err();
        assert!(err.contains("bad value"), "{err}");
        let err = WordVectors::from_glove_text("floor\n", "toy").unwrap_err();
        assert!(err.contains("line 1"), "{err}");
    }
}
