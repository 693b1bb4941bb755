//! Tests of the shared plot style: tick labels, fonts and markers across plot kinds.
