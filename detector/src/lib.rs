//! The feedlab detectors (LSTM-VAE and baselines) read datasets through
//! `feedlab-dataset` and never link MuJoCo. The models arrive with the detector issue;
//! for now this crate holds the shape of the dependency graph.
