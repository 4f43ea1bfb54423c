//! AI-BMI integration tests: one binary, one module per area. They run the real `aibmi` binary (and the
//! runtime in-process) over Zenoh on this machine only: loopback sockets, or an in-process session.

mod bad_input;
mod clock;
mod copilot;
mod copilot_actor;
mod corrupt_files;
mod crash;
mod data;
mod decoder_restart;
mod dsp_reference;
mod eegmmidb;
mod export;
mod fault_injection;
mod intruder;
mod kf_reference;
mod kinds;
mod lab;
mod lab_tls;
mod lsl;
mod netns;
mod netns_secured;
mod referee_restart;
mod robot;
mod robot_actors;
mod session;
mod support;
mod train_recording;
mod two_processes;
mod workspace;
