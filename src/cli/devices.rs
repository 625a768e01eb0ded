//! `vbspc devices`: list the GPU adapters wgpu can see.

use vbspc::error::Result;

pub fn run() -> Result<()> {
    let all = vbspc::gpu::adapters();
    if all.is_empty() {
        println!("no GPU adapter found (install a Vulkan driver, e.g. Debian's mesa-vulkan-drivers; a GL adapter is used only where WGPU_BACKEND names gl); --backend auto uses the CPU");
    }
    for a in all {
        println!(
            "{} ({:?}, {:?}, driver {} {})",
            a.name, a.device_type, a.backend, a.driver, a.driver_info
        );
    }
    Ok(())
}
