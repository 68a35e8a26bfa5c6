//! Basin cells and push verdicts as the command line's `--json` and result files give them,
//! shared with the web API.

use crate::simulation::outcome_record;
use biped_runtime::robustness::{BasinCell, Class, FootLoss, PushVerdict, Verdict};
use serde_json::{Value, json};

/// A class's name in files: `converged`, `failed` or `neither`.
pub fn class_name(class: Class) -> &'static str {
    match class {
        Class::Converged => "converged",
        Class::Failed => "failed",
        Class::Neither => "neither",
    }
}

/// A cell: `i`, `j`, `x`, `y`, `class`, and `steps` (converged), `failed_in_step` and
/// `outcome` (failed) or `distance` (neither).
pub fn cell_record(cell: &BasinCell) -> Value {
    let ((i, j), (x, y)) = (cell.index, cell.at);
    let mut json = json!({ "i": i, "j": j, "x": x, "y": y, "class": class_name(cell.verdict.class()) });
    match &cell.verdict {
        Verdict::Converged { steps } => json["steps"] = (*steps).into(),
        Verdict::Failed { step, outcome } => {
            json["failed_in_step"] = (*step).into();
            json["outcome"] = outcome_record(outcome);
        }
        Verdict::Neither { distance } => json["distance"] = (*distance).into(),
    }
    json
}

/// A push's verdict: `kind`, `survived`, and what it depends on: `steps` (recovered), `message`
/// and `friction_ratio` (the foot lost), `in_step` (0 for the pushed step) and `outcome` (a
/// failed step), `distance` (neither recovered nor failed).
pub fn push_verdict_record(verdict: &PushVerdict) -> Value {
    let mut json = json!({ "kind": verdict.kind(), "survived": verdict.survived() });
    match verdict {
        PushVerdict::Recovered { steps } => json["steps"] = (*steps).into(),
        PushVerdict::FootLost(loss) => {
            json["message"] = loss.to_string().into();
            if let FootLoss::Slip { ratio, .. } = loss {
                json["friction_ratio"] = (*ratio).into();
            }
        }
        PushVerdict::PushedStepFailed(outcome) => {
            json["in_step"] = 0.into();
            json["outcome"] = outcome_record(outcome);
        }
        PushVerdict::NotRecovered(Verdict::Failed { step, outcome }) => {
            json["in_step"] = (step + 1).into();
            json["outcome"] = outcome_record(outcome);
        }
        PushVerdict::NotRecovered(Verdict::Neither { distance }) => json["distance"] = (*distance).into(),
        PushVerdict::NotRecovered(Verdict::Converged { .. }) => {}
    }
    json
}
