//! The paper's conclusions tested on a study's results (filled in by the findings work).
