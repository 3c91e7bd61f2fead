//! The walking controller: plan handling, tracking and force distribution per tick (being written).
