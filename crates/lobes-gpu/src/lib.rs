//! lobes-gpu: the lobes models on the GPU through wgpu.
