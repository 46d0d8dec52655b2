//! What the paper (Huang, Liu, Su, NeurIPS 2019) reports, for the report to set beside ours.
//!
//! The paper states numbers only in Table 1 (Large AntMaze); every other result is a figure.
//! For those, [`reference()`] gives the figure and the claim the text makes, never a number read
//! off a plot.

/// Env-step marks of the paper's Table 1.
pub const LARGE_ANTMAZE_MARKS: [f64; 7] = [0.5e6, 0.75e6, 1e6, 1.25e6, 1.5e6, 1.75e6, 2e6];

/// Table 1 of the paper: success rate on Large AntMaze at [`LARGE_ANTMAZE_MARKS`].
pub const LARGE_ANTMAZE: [(&str, [f64; 7]); 4] = [
    ("Ours Sparse", [0.0, 0.03, 0.3, 0.4, 0.45, 0.5, 0.5]),
    ("HIRO Sparse", [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
    ("Ours Dense", [0.0, 0.09, 0.45, 0.5, 0.7, 0.8, 0.9]),
    ("HIRO Dense", [0.0, 0.0, 0.0, 0.1, 0.4, 0.6, 0.8]),
];

/// The paper's own statement on an experiment: its figure and the claim of the text
/// (qualitative unless the paper gives numbers).
pub fn reference(experiment: &str) -> Option<&'static str> {
    Some(match experiment.trim_end_matches("-her") {
        "fourroom" => {
            "Paper Fig. 2d (figure only, no numbers): success rate of the planner vs DQN+HER on FourRoom; the planner is better."
        }
        "fourroom-mde" => {
            "Paper Fig. 2b (figure only): \"Our method has a much lower MDE at the very beginning stage, which means that the estimated value is more accurate.\""
        }
        "fourroom-max-distance" => {
            "Paper Fig. 2c (figure only): \"the planning module have a larger output range than DQN\" (the network alone underestimates distances to distant goals)."
        }
        "reach2d" => {
            "Paper Fig. 4a (figure only): on 2DReach \"our method achieves better performance\" than HER."
        }
        "push2d" => {
            "Paper Fig. 4b (figure only): on 2DPush \"our method achieves better performance\" than HER."
        }
        "fetch-reach-blocked" => {
            "Paper Fig. 4c (figure only): better than HER on BlockedFetchReach, \"but the improvement is not so remarkable\" (horizon 50)."
        }
        "fetch-push" => {
            "Paper Fig. 4d (figure only): better than HER on FetchPush, \"but the improvement is not so remarkable\" (horizon 50)."
        }
        "pointmaze" => {
            "Paper Fig. 4e (figure only): on PointMaze (12×12, test goal on the far side within 500 steps) planning is \"significantly better and remains stable, while HER can hardly learn a reliable policy\"."
        }
        "antmaze" => {
            "Paper Fig. 4f (figure only): on AntMaze (12×12) planning is \"significantly better and remains stable, while HER can hardly learn a reliable policy\"."
        }
        "acrobot" => "Paper Fig. 4h (figure only): Acrobot, planner vs HER.",
        "antmaze-complex" => "Paper Fig. 4g (figure only): Complex AntMaze (56×56), planner vs HER.",
        "antmaze-large" | "antmaze-large-dense" => {
            "Paper Table 1 gives numbers; see the Large AntMaze table (ours sparse 0.5 and dense 0.9 at 2M env steps)."
        }
        "antmaze-levels" => {
            "Paper Fig. 5 (figure only): over 0–2.5M env steps, easier levels are mastered sooner and with fewer steps, and stay more stable."
        }
        "antmaze-fps" => {
            "Paper Fig. 6b (figure only): on fixed-start AntMaze \"FPS has much higher success rate than uniform sampling\"."
        }
        "reach2d-heatmap" => {
            "Paper Fig. 6a (figure only, AntMaze after 0.8M steps): \"our method is generally robust under different choices of hyper-parameters\"; too small τ or too few landmarks leave the graph disconnected."
        }
        "map" => {
            "Paper Fig. 6c (figure only): with FPS, \"landmarks expand gradually towards the goal\" over four training stages."
        }
        _ => return None,
    })
}
