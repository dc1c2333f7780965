pub mod hev4d;
