//! The policy graphs run in a fixed order of operations: the same bits on every CPU.
//!
//! A physics episode is chaotic: an action that differs in its last bit moves a foot a little, the box a
//! little more, and a hundred control steps later the episode can end otherwise. tract chooses its
//! matrix kernels by what the CPU offers (on x86-64, AVX-512 or AVX2 with FMA), and those kernels sum
//! in different orders, so one binary printed different physics benchmarks on two machines (Ours on S4:
//! 9/10 on one, 7/10 on the other) while the simulator itself agreed bit for bit (`fingerprint.rs`).
//!
//! This module runs the small graphs that policies are (a normalizer and dense layers) with plain f32
//! arithmetic in one order: every dot product sums its terms first to last, Rust never fuses a multiply
//! and an add, and the nonlinearities come from `libm`, software with no CPU dispatch. The loops are
//! written so the compiler can vectorize them across outputs (which does not change any sum), so a
//! step costs no more than tract's.
//!
//! What it runs: a graph with one f32 input of shape `[1, n]` and one output, built from `Gemm`,
//! `MatMul` (by a constant matrix), `Add`, `Sub`, `Mul`, `Div` (a runtime vector with a constant or
//! another vector of its length), `Elu`, `Relu`, `LeakyRelu`, `Tanh`, `Sigmoid`, `Neg`, `Identity`,
//! `Clip` and `Constant`, with weights inside the file. Anything else is refused when the graph loads,
//! with the node and the operator named. tract-onnx reads the protobuf.

use std::collections::HashMap;
use tract_onnx::pb;

/// The operators this interpreter runs, as an error names them.
pub const OPERATORS: &str = "Gemm, MatMul, Add, Sub, Mul, Div, Elu, Relu, LeakyRelu, Tanh, Sigmoid, Neg, Identity, Clip, Constant";

/// ONNX's code for f32 tensors (`TensorProto.DataType.FLOAT`).
const ONNX_FLOAT: i32 = 1;
/// ONNX's code for data stored in another file (`TensorProto.DataLocation.EXTERNAL`).
const ONNX_EXTERNAL: i32 = 1;

/// A graph ready to run: its steps in order over numbered row vectors, slot 0 being the input and
/// slot `i + 1` what step `i` gives.
#[derive(Clone, Debug)]
pub(crate) struct Graph {
    input_dim: usize,
    steps: Vec<Step>,
    /// Lengths of the row vectors, by slot.
    widths: Vec<usize>,
    output: usize,
}

#[derive(Clone, Debug)]
enum Step {
    /// `out = alpha · (x · W) + beta · c`, `W` stored `[k][n]` row-major.
    Dense {
        x: usize,
        w: Vec<f32>,
        bias: Option<Vec<f32>>,
        alpha: f32,
        beta: f32,
        out: usize,
    },
    /// An elementwise operator of a vector and a constant of its length (broadcast from one value).
    WithConst {
        op: Binary,
        x: usize,
        c: Vec<f32>,
        /// Whether the constant is the left operand (`c - x` rather than `x - c`).
        const_first: bool,
    },
    /// An elementwise operator of two vectors of one length.
    Both {
        op: Binary,
        a: usize,
        b: usize,
    },
    Unary {
        op: Unary,
        x: usize,
    },
}

#[derive(Clone, Copy, Debug)]
enum Binary {
    Add,
    Sub,
    Mul,
    Div,
}

impl Binary {
    fn apply(self, a: f32, b: f32) -> f32 {
        match self {
            Binary::Add => a + b,
            Binary::Sub => a - b,
            Binary::Mul => a * b,
            Binary::Div => a / b,
        }
    }
}

#[derive(Clone, Copy, Debug)]
enum Unary {
    Elu(f32),
    Relu,
    LeakyRelu(f32),
    Tanh,
    Sigmoid,
    Neg,
    Identity,
    Clip(f32, f32),
}

impl Unary {
    fn apply(self, x: f32) -> f32 {
        match self {
            // ONNX: alpha · (exp(x) − 1) below zero; expm1 is that without the cancellation.
            Unary::Elu(alpha) => {
                if x < 0.0 {
                    alpha * libm::expm1f(x)
                } else {
                    x
                }
            }
            Unary::Relu => {
                if x < 0.0 {
                    0.0
                } else {
                    x
                }
            }
            Unary::LeakyRelu(alpha) => {
                if x < 0.0 {
                    alpha * x
                } else {
                    x
                }
            }
            Unary::Tanh => libm::tanhf(x),
            Unary::Sigmoid => 1.0 / (1.0 + libm::expf(-x)),
            Unary::Neg => -x,
            Unary::Identity => x,
            Unary::Clip(lo, hi) => {
                if x < lo {
                    lo
                } else if x > hi {
                    hi
                } else {
                    x
                }
            }
        }
    }
}

/// What a name of the graph stands for while it is compiled.
#[derive(Clone, Debug)]
enum Value {
    /// A row vector computed at run time: its slot.
    Runtime(usize),
    /// A constant: its dimensions and values (row-major).
    Const(Vec<usize>, Vec<f32>),
}

impl Graph {
    /// Compiles `model`, whose one input is `[1, input_dim]` f32. The error says what does not fit.
    pub(crate) fn compile(model: &pb::ModelProto, input_dim: usize) -> Result<Self, String> {
        let graph = model
            .graph
            .as_ref()
            .ok_or_else(|| "the model holds no graph".to_string())?;
        let mut values: HashMap<String, Value> = HashMap::new();
        for t in &graph.initializer {
            let (dims, data) = tensor(t)?;
            values.insert(t.name.clone(), Value::Const(dims, data));
        }
        let inputs = runtime_inputs(graph);
        let [input] = inputs.as_slice() else {
            return Err(format!(
                "the graph has {} inputs; a policy takes one, [1, {input_dim}] f32",
                inputs.len()
            ));
        };
        let mut out = Graph {
            input_dim,
            steps: Vec::new(),
            widths: vec![input_dim],
            output: 0,
        };
        values.insert(input.name.clone(), Value::Runtime(0));
        for (index, node) in graph.node.iter().enumerate() {
            let name = if node.name.is_empty() {
                format!("node {index} ({})", node.op_type)
            } else {
                format!("node `{}` ({})", node.name, node.op_type)
            };
            let produced = out
                .node(node, &values)
                .map_err(|reason| format!("{name}: {reason}"))?;
            let [output] = node.output.as_slice() else {
                return Err(format!(
                    "{name}: gives {} outputs, one is run",
                    node.output.len()
                ));
            };
            values.insert(output.clone(), produced);
        }
        let [output] = graph.output.as_slice() else {
            return Err(format!(
                "the graph has {} outputs; a policy gives one",
                graph.output.len()
            ));
        };
        match values.get(&output.name) {
            Some(Value::Runtime(slot)) => out.output = *slot,
            Some(Value::Const(..)) => {
                return Err(format!(
                    "the output `{}` does not depend on the observation",
                    output.name
                ));
            }
            None => {
                return Err(format!("the output `{}` is given by no node", output.name));
            }
        }
        Ok(out)
    }

    /// The length of the output row.
    pub(crate) fn output_dim(&self) -> usize {
        self.widths[self.output]
    }

    /// Runs the graph on one observation of the input's length.
    pub(crate) fn run(&self, input: &[f32]) -> Vec<f32> {
        debug_assert_eq!(input.len(), self.input_dim);
        let mut slots: Vec<Vec<f32>> = Vec::with_capacity(self.widths.len());
        slots.push(input.to_vec());
        for step in &self.steps {
            let value = match step {
                Step::Dense {
                    x,
                    w,
                    bias,
                    alpha,
                    beta,
                    out,
                } => {
                    let x = &slots[*x];
                    let n = self.widths[*out];
                    let mut acc = vec![0.0f32; n];
                    // Sums each output's terms in input order; the inner loop runs across outputs.
                    for (xi, row) in x.iter().zip(w.chunks_exact(n)) {
                        for (a, wij) in acc.iter_mut().zip(row) {
                            *a += xi * wij;
                        }
                    }
                    match bias {
                        Some(c) => {
                            for (a, cj) in acc.iter_mut().zip(c) {
                                *a = alpha * *a + beta * cj;
                            }
                        }
                        None => {
                            for a in acc.iter_mut() {
                                *a *= alpha;
                            }
                        }
                    }
                    acc
                }
                Step::WithConst {
                    op,
                    x,
                    c,
                    const_first,
                } => slots[*x]
                    .iter()
                    .zip(c)
                    .map(|(&x, &c)| {
                        if *const_first {
                            op.apply(c, x)
                        } else {
                            op.apply(x, c)
                        }
                    })
                    .collect(),
                Step::Both { op, a, b } => slots[*a]
                    .iter()
                    .zip(&slots[*b])
                    .map(|(&a, &b)| op.apply(a, b))
                    .collect(),
                Step::Unary { op, x } => slots[*x].iter().map(|&x| op.apply(x)).collect(),
            };
            slots.push(value);
        }
        slots.swap_remove(self.output)
    }

    fn slot(&mut self, width: usize) -> usize {
        self.widths.push(width);
        self.widths.len() - 1
    }

    /// Adds the step of one node and says what its output is.
    fn node(
        &mut self,
        node: &pb::NodeProto,
        values: &HashMap<String, Value>,
    ) -> Result<Value, String> {
        if !node.domain.is_empty() && node.domain != "ai.onnx" {
            return Err(format!(
                "operators of domain `{}` are not run (this version runs {OPERATORS})",
                node.domain
            ));
        }
        let input = |i: usize| -> Result<Option<&Value>, String> {
            match node.input.get(i).map(String::as_str) {
                None | Some("") => Ok(None),
                Some(name) => values
                    .get(name)
                    .map(Some)
                    .ok_or_else(|| format!("reads `{name}`, which no earlier node gives")),
            }
        };
        let required = |i: usize| -> Result<&Value, String> {
            input(i)?.ok_or_else(|| format!("input {i} is missing"))
        };
        let unary = |this: &mut Self, op: Unary| -> Result<Value, String> {
            match required(0)? {
                Value::Runtime(x) => {
                    let x = *x;
                    let out = this.slot(this.widths[x]);
                    this.steps.push(Step::Unary { op, x });
                    Ok(Value::Runtime(out))
                }
                Value::Const(dims, data) => Ok(Value::Const(
                    dims.clone(),
                    data.iter().map(|&x| op.apply(x)).collect(),
                )),
            }
        };
        let op = node.op_type.as_str();
        match op {
            "Gemm" | "MatMul" => {
                let gemm = op == "Gemm";
                let (alpha, beta) = if gemm {
                    (
                        attr_f(node, "alpha").unwrap_or(1.0),
                        attr_f(node, "beta").unwrap_or(1.0),
                    )
                } else {
                    (1.0, 1.0)
                };
                if gemm && attr_i(node, "transA").unwrap_or(0) != 0 {
                    return Err("transA is not run: the observation is the left operand".into());
                }
                let trans_b = gemm && attr_i(node, "transB").unwrap_or(0) != 0;
                let Value::Runtime(x) = required(0)? else {
                    return Err("the left operand must depend on the observation".into());
                };
                let x = *x;
                let k = self.widths[x];
                let Value::Const(dims, data) = required(1)? else {
                    return Err("the right operand must be a constant matrix".into());
                };
                let (rows, cols) = match dims.as_slice() {
                    [r, c] => (*r, *c),
                    _ => return Err(format!("the matrix has shape {dims:?}, not two dimensions")),
                };
                let (kk, n) = if trans_b { (cols, rows) } else { (rows, cols) };
                if kk != k {
                    return Err(format!(
                        "a [1, {k}] row times a matrix of {kk} rows (shape {dims:?}{})",
                        if trans_b { ", transposed" } else { "" }
                    ));
                }
                let w = if trans_b {
                    let mut w = vec![0.0f32; k * n];
                    for j in 0..n {
                        for i in 0..k {
                            w[i * n + j] = data[j * k + i];
                        }
                    }
                    w
                } else {
                    data.clone()
                };
                let bias = match if gemm { input(2)? } else { None } {
                    None => None,
                    Some(Value::Const(dims, data)) => Some(broadcast(dims, data, n)?),
                    Some(Value::Runtime(_)) => {
                        return Err("the bias must be a constant".into());
                    }
                };
                let out = self.slot(n);
                self.steps.push(Step::Dense {
                    x,
                    w,
                    bias,
                    alpha,
                    beta,
                    out,
                });
                Ok(Value::Runtime(out))
            }
            "Add" | "Sub" | "Mul" | "Div" => {
                let op = match op {
                    "Add" => Binary::Add,
                    "Sub" => Binary::Sub,
                    "Mul" => Binary::Mul,
                    _ => Binary::Div,
                };
                match (required(0)?, required(1)?) {
                    (Value::Runtime(a), Value::Runtime(b)) => {
                        let (a, b) = (*a, *b);
                        if self.widths[a] != self.widths[b] {
                            return Err(format!(
                                "rows of {} and {} values",
                                self.widths[a], self.widths[b]
                            ));
                        }
                        let out = self.slot(self.widths[a]);
                        self.steps.push(Step::Both { op, a, b });
                        Ok(Value::Runtime(out))
                    }
                    (Value::Runtime(x), Value::Const(dims, data))
                    | (Value::Const(dims, data), Value::Runtime(x)) => {
                        let const_first = matches!(required(0)?, Value::Const(..));
                        let x = *x;
                        let c = broadcast(dims, data, self.widths[x])?;
                        let out = self.slot(self.widths[x]);
                        self.steps.push(Step::WithConst {
                            op,
                            x,
                            c,
                            const_first,
                        });
                        Ok(Value::Runtime(out))
                    }
                    (Value::Const(da, a), Value::Const(db, b)) => {
                        // Folded now; one side may be a single value.
                        if a.len() == b.len() {
                            let dims = if da.len() >= db.len() { da } else { db };
                            let v = a.iter().zip(b).map(|(&x, &y)| op.apply(x, y)).collect();
                            Ok(Value::Const(dims.clone(), v))
                        } else if b.len() == 1 {
                            Ok(Value::Const(
                                da.clone(),
                                a.iter().map(|&x| op.apply(x, b[0])).collect(),
                            ))
                        } else if a.len() == 1 {
                            Ok(Value::Const(
                                db.clone(),
                                b.iter().map(|&y| op.apply(a[0], y)).collect(),
                            ))
                        } else {
                            Err(format!("constants of shapes {da:?} and {db:?}"))
                        }
                    }
                }
            }
            "Elu" => unary(self, Unary::Elu(attr_f(node, "alpha").unwrap_or(1.0))),
            "Relu" => unary(self, Unary::Relu),
            "LeakyRelu" => unary(
                self,
                Unary::LeakyRelu(attr_f(node, "alpha").unwrap_or(0.01)),
            ),
            "Tanh" => unary(self, Unary::Tanh),
            "Sigmoid" => unary(self, Unary::Sigmoid),
            "Neg" => unary(self, Unary::Neg),
            "Identity" => unary(self, Unary::Identity),
            "Clip" => {
                // Opset 11 and later give the bounds as inputs, earlier ones as attributes.
                let bound = |i: usize, attr: &str, default: f32| -> Result<f32, String> {
                    match input(i)? {
                        Some(Value::Const(_, v)) if v.len() == 1 => Ok(v[0]),
                        Some(_) => Err(format!("bound {i} must be a single constant")),
                        None => Ok(attr_f(node, attr).unwrap_or(default)),
                    }
                };
                let lo = bound(1, "min", f32::NEG_INFINITY)?;
                let hi = bound(2, "max", f32::INFINITY)?;
                unary(self, Unary::Clip(lo, hi))
            }
            "Constant" => {
                let attr = node
                    .attribute
                    .first()
                    .ok_or_else(|| "gives no value".to_string())?;
                match attr.name.as_str() {
                    "value" => {
                        let t = attr
                            .t
                            .as_ref()
                            .ok_or_else(|| "`value` holds no tensor".to_string())?;
                        let (dims, data) = tensor(t)?;
                        Ok(Value::Const(dims, data))
                    }
                    "value_float" => Ok(Value::Const(Vec::new(), vec![attr.f])),
                    "value_floats" => {
                        Ok(Value::Const(vec![attr.floats.len()], attr.floats.clone()))
                    }
                    other => Err(format!("a constant given as `{other}` is not run")),
                }
            }
            other => Err(format!(
                "operator `{other}` is not run (this version runs {OPERATORS})"
            )),
        }
    }
}

/// The inputs of `graph` that are not initializers (older files list the weights among the inputs too):
/// what the graph is fed at run time, one for a policy.
pub(crate) fn runtime_inputs(graph: &pb::GraphProto) -> Vec<&pb::ValueInfoProto> {
    graph
        .input
        .iter()
        .filter(|i| !graph.initializer.iter().any(|t| t.name == i.name))
        .collect()
}

/// A constant as a row of `n` values: `n` of them, or one repeated. Its other dimensions must be 1.
fn broadcast(dims: &[usize], data: &[f32], n: usize) -> Result<Vec<f32>, String> {
    let leading_ones = dims.iter().rev().skip(1).all(|&d| d == 1);
    if data.len() == 1 {
        Ok(vec![data[0]; n])
    } else if data.len() == n && leading_ones && dims.last() == Some(&n) {
        Ok(data.to_vec())
    } else {
        Err(format!(
            "a constant of shape {dims:?} does not broadcast to a row of {n}"
        ))
    }
}

/// The dimensions and values of an f32 tensor stored inside the file.
fn tensor(t: &pb::TensorProto) -> Result<(Vec<usize>, Vec<f32>), String> {
    let what = if t.name.is_empty() {
        "a constant".to_string()
    } else {
        format!("tensor `{}`", t.name)
    };
    if t.data_type != ONNX_FLOAT {
        return Err(format!(
            "{what} has ONNX data type {}, a policy's weights are f32 (1)",
            t.data_type
        ));
    }
    if t.data_location == Some(ONNX_EXTERNAL) || !t.external_data.is_empty() {
        return Err(format!(
            "{what} is stored in another file; a policy's weights must be inside the graph"
        ));
    }
    let dims = t
        .dims
        .iter()
        .map(|&d| usize::try_from(d).map_err(|_| format!("{what} has dimension {d}")))
        .collect::<Result<Vec<usize>, String>>()?;
    let count = dims
        .iter()
        .try_fold(1usize, |n, &d| n.checked_mul(d))
        .ok_or_else(|| format!("{what} has dimensions {dims:?}, too many values"))?;
    let data: Vec<f32> = if !t.raw_data.is_empty() {
        t.raw_data
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect()
    } else {
        t.float_data.clone()
    };
    if data.len() != count || (!t.raw_data.is_empty() && t.raw_data.len() != 4 * count) {
        return Err(format!(
            "{what} has shape {dims:?} ({count} values) but holds {}",
            data.len()
        ));
    }
    Ok((dims, data))
}

fn attr<'a>(node: &'a pb::NodeProto, name: &str) -> Option<&'a pb::AttributeProto> {
    node.attribute.iter().find(|a| a.name == name)
}

fn attr_f(node: &pb::NodeProto, name: &str) -> Option<f32> {
    attr(node, name).map(|a| a.f)
}

fn attr_i(node: &pb::NodeProto, name: &str) -> Option<i64> {
    attr(node, name).map(|a| a.i)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f32_tensor(name: &str, dims: &[i64], data: &[f32]) -> pb::TensorProto {
        pb::TensorProto {
            name: name.into(),
            dims: dims.to_vec(),
            data_type: ONNX_FLOAT,
            float_data: data.to_vec(),
            ..Default::default()
        }
    }

    fn node(op: &str, inputs: &[&str], output: &str) -> pb::NodeProto {
        pb::NodeProto {
            op_type: op.into(),
            input: inputs.iter().map(|s| s.to_string()).collect(),
            output: vec![output.into()],
            ..Default::default()
        }
    }

    fn model(
        initializers: Vec<pb::TensorProto>,
        nodes: Vec<pb::NodeProto>,
        output: &str,
    ) -> pb::ModelProto {
        pb::ModelProto {
            graph: Some(pb::GraphProto {
                node: nodes,
                initializer: initializers,
                input: vec![pb::ValueInfoProto {
                    name: "obs".into(),
                    ..Default::default()
                }],
                output: vec![pb::ValueInfoProto {
                    name: output.into(),
                    ..Default::default()
                }],
                ..Default::default()
            }),
            ..Default::default()
        }
    }

    #[test]
    fn a_normalized_gemm_computes_what_onnx_defines() {
        // ((x - m) / s) · Bᵀ + c, B = [[1, 2], [3, 4], [5, 6]] (transB), then Elu and Clip.
        let m = model(
            vec![
                f32_tensor("m", &[2], &[1.0, 2.0]),
                f32_tensor("s", &[1, 2], &[2.0, 4.0]),
                f32_tensor("b", &[3, 2], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]),
                f32_tensor("c", &[3], &[0.5, -10.0, 0.0]),
                f32_tensor("hi", &[], &[2.0]),
            ],
            vec![
                node("Sub", &["obs", "m"], "d"),
                node("Div", &["d", "s"], "n"),
                pb::NodeProto {
                    attribute: vec![pb::AttributeProto {
                        name: "transB".into(),
                        i: 1,
                        ..Default::default()
                    }],
                    ..node("Gemm", &["n", "b", "c"], "y")
                },
                node("Elu", &["y"], "e"),
                node("Clip", &["e", "", "hi"], "out"),
            ],
            "out",
        );
        let g = Graph::compile(&m, 2).expect("compiles");
        assert_eq!(g.output_dim(), 3);
        // n = [(3-1)/2, (6-2)/4] = [1, 1]; y = [1+2+0.5, 3+4-10, 5+6] = [3.5, -3, 11].
        let y = g.run(&[3.0, 6.0]);
        assert_eq!(y[0], 2.0, "clipped at 2");
        assert_eq!(y[1], libm::expm1f(-3.0));
        assert_eq!(y[2], 2.0);
    }

    #[test]
    fn what_it_does_not_run_is_named() {
        let m = model(vec![], vec![node("Conv", &["obs"], "out")], "out");
        let e = Graph::compile(&m, 4).expect_err("Conv");
        assert!(e.contains("Conv") && e.contains("Gemm"), "{e}");
        let m = model(
            vec![f32_tensor("w", &[3, 2], &[0.0; 6])],
            vec![node("MatMul", &["obs", "w"], "out")],
            "out",
        );
        let e = Graph::compile(&m, 4).expect_err("4 into 3");
        assert!(e.contains("[1, 4]") && e.contains("3 rows"), "{e}");
        let m = model(vec![], vec![node("Relu", &["nothing"], "out")], "out");
        let e = Graph::compile(&m, 4).expect_err("dangling");
        assert!(e.contains("`nothing`"), "{e}");
        let mut short = f32_tensor("w", &[4, 2], &[0.0; 3]);
        let m = model(vec![short.clone()], vec![], "obs");
        assert!(
            Graph::compile(&m, 4)
                .expect_err("short")
                .contains("holds 3")
        );
        short.data_type = 7;
        let m = model(vec![short], vec![], "obs");
        assert!(Graph::compile(&m, 4).expect_err("int64").contains("f32"));
    }
}
