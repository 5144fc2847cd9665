//! The window's input: keys, mouse and window events, turned into settings, camera moves and
//! redraw requests (redraw on change).

use winit::application::ApplicationHandler;
use winit::dpi::PhysicalPosition;
use winit::event::{ElementState, KeyEvent, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::ActiveEventLoop;
use winit::keyboard::{Key, NamedKey};
use winit::window::WindowId;

use super::{App, Drawn, EXPOSURE_STEP};

impl App {
    fn key(&mut self, event_loop: &ActiveEventLoop, event: &KeyEvent) {
        if event.state != ElementState::Pressed {
            return;
        }
        match event.logical_key.as_ref() {
            Key::Named(NamedKey::Escape) | Key::Character("q" | "Q") => event_loop.exit(),
            Key::Character("s" | "S") => {
                self.settings.shadows = !self.settings.shadows;
                // The mean is of shaded images: glow and exposure come after it, shadows not.
                if let Some(mean) = self.mean.as_mut() {
                    mean.restart();
                }
            }
            Key::Character("g" | "G") => {
                self.settings.glow = match self.settings.glow {
                    Some(_) => None,
                    None => Some(self.glow),
                };
            }
            Key::Named(NamedKey::F1) => {
                if let Some(overlay) = self.overlay.as_mut() {
                    overlay.visible = !overlay.visible;
                }
            }
            Key::Character("h" | "H") => self.help = !self.help,
            Key::Character("p" | "P") => self.capture_requested = true,
            Key::Character("r" | "R") => self.reload_scene(),
            Key::Character("o" | "O") => {
                if let Some(overlay) = self.overlay.as_mut() {
                    overlay.open_file_dialog();
                }
            }
            Key::Character("v" | "V") => {
                self.settings.debug_view = super::panel::next_view(self.settings.debug_view)
            }
            Key::Character("+" | "=") => self.settings.exposure *= EXPOSURE_STEP,
            Key::Character("-" | "_") => self.settings.exposure /= EXPOSURE_STEP,
            _ => {}
        }
    }

    fn cursor_moved(&mut self, position: PhysicalPosition<f64>) {
        if !self.dragging {
            return;
        }
        if let Some(from) = self.drag_from.replace(position) {
            self.orbit
                .drag((position.x - from.x) as f32, (position.y - from.y) as f32);
            self.camera_stale = true;
        }
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.target.is_none() {
            if let Err(e) = self.open_window(event_loop) {
                self.fail(event_loop, e);
            }
        }
    }

    /// A shader was saved (`shader_reload.rs`): the next frame rebuilds the pipelines.
    fn user_event(&mut self, _event_loop: &ActiveEventLoop, _event: ()) {
        self.request_redraw();
    }

    fn exiting(&mut self, _event_loop: &ActiveEventLoop) {
        self.close_window();
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        if let (Some(overlay), Some(target)) = (self.overlay.as_mut(), self.target.as_ref()) {
            let response = overlay.on_window_event(&target.window, &event);
            if response.repaint {
                target.window.request_redraw();
            }
            if response.consumed {
                return;
            }
        }
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::DroppedFile(path) => self.open_file(&path),
            WindowEvent::Resized(_) => {
                self.resized = true;
                self.request_redraw();
            }
            WindowEvent::KeyboardInput { event, .. } => {
                // An open file dialog takes the keys (egui has them already): Esc closes it.
                if !self.overlay.as_ref().is_some_and(|o| o.file_dialog_open()) {
                    self.key(event_loop, &event);
                }
                self.request_redraw();
            }
            WindowEvent::MouseInput {
                state,
                button: MouseButton::Left,
                ..
            } => {
                self.dragging = state == ElementState::Pressed;
                self.drag_from = None;
            }
            WindowEvent::CursorMoved { position, .. } => {
                self.cursor_moved(position);
                if self.camera_stale {
                    self.request_redraw();
                }
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                self.orbit.zoom(steps);
                self.camera_stale = true;
                self.request_redraw();
            }
            WindowEvent::RedrawRequested => match self.draw() {
                Ok(Drawn::Presented)
                    if self.frame_limit.is_some_and(|n| self.stats.frames >= n) =>
                {
                    event_loop.exit()
                }
                // Redraw on change: a scripted run draws its frames, a still view until it is
                // refined; otherwise only events ask for the next frame.
                Ok(Drawn::Presented) if self.frame_limit.is_some() || self.refining() => {
                    self.request_redraw()
                }
                Ok(Drawn::Presented) => {}
                Ok(Drawn::Retry) => self.request_redraw(),
                // The next `Resized` asks for a redraw.
                Ok(Drawn::Hidden) => {}
                Err(e) => self.fail(event_loop, e),
            },
            _ => {}
        }
    }
}
