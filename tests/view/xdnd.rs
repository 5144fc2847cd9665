//! A drag-and-drop source on an X display (the XDND protocol, version 5): the test of a file
//! dropped on the window needs one, as xdotool cannot drag files. It owns the XdndSelection,
//! announces `text/uri-list` to the target (Enter, Position), answers the target's request for
//! the data, drops (Drop) and waits for the target's Finished.

use std::time::{Duration, Instant};

use x11rb::connection::Connection;
use x11rb::protocol::xproto::{
    Atom, AtomEnum, ClientMessageEvent, ConnectionExt, CreateWindowAux, EventMask, PropMode,
    SelectionNotifyEvent, Window, WindowClass, SELECTION_NOTIFY_EVENT,
};
use x11rb::protocol::Event;
use x11rb::rust_connection::RustConnection;
use x11rb::wrapper::ConnectionExt as _;
use x11rb::{COPY_DEPTH_FROM_PARENT, CURRENT_TIME};

pub struct Display {
    conn: RustConnection,
    root: Window,
}

impl Display {
    pub fn connect(name: &str) -> Display {
        let (conn, screen) = x11rb::connect(Some(name)).expect("connect to the X display");
        let root = conn.setup().roots[screen].root;
        Display { conn, root }
    }

    fn atom(&self, name: &str) -> Atom {
        self.conn
            .intern_atom(false, name.as_bytes())
            .unwrap()
            .reply()
            .unwrap()
            .atom
    }

    /// The top-level window whose name starts with `prefix`, waiting for it up to `timeout`.
    pub fn find_window(&self, prefix: &str, timeout: Duration) -> Option<Window> {
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline {
            let tree = self.conn.query_tree(self.root).unwrap().reply().unwrap();
            for window in tree.children {
                let name = self
                    .conn
                    .get_property(false, window, AtomEnum::WM_NAME, AtomEnum::ANY, 0, 256)
                    .unwrap()
                    .reply();
                if name.is_ok_and(|n| n.value.starts_with(prefix.as_bytes())) {
                    return Some(window);
                }
            }
            std::thread::sleep(Duration::from_millis(200));
        }
        None
    }

    fn send(&self, target: Window, message: &str, data: [u32; 5]) {
        let event = ClientMessageEvent::new(32, target, self.atom(message), data);
        self.conn
            .send_event(false, target, EventMask::NO_EVENT, event)
            .unwrap();
        self.conn.flush().unwrap();
    }

    /// Drags `uri` (a `file://` URI) from a window of its own onto `target` and drops it;
    /// whether the target accepted the drop (its Finished says so).
    pub fn drop_uri(&self, target: Window, uri: &str) -> bool {
        let conn = &self.conn;
        let source = conn.generate_id().unwrap();
        conn.create_window(
            COPY_DEPTH_FROM_PARENT,
            source,
            self.root,
            0,
            0,
            1,
            1,
            0,
            WindowClass::INPUT_OUTPUT,
            0,
            &CreateWindowAux::new(),
        )
        .unwrap();
        let selection = self.atom("XdndSelection");
        let uri_list = self.atom("text/uri-list");
        conn.set_selection_owner(source, selection, CURRENT_TIME)
            .unwrap();
        let (status, finished) = (self.atom("XdndStatus"), self.atom("XdndFinished"));
        self.send(target, "XdndEnter", [source, 5 << 24, uri_list, 0, 0]);
        // Over the window's top-left corner (root coordinates: no window manager here).
        let position = (10 << 16) | 10;
        let copy = self.atom("XdndActionCopy");
        self.send(
            target,
            "XdndPosition",
            [source, 0, position, CURRENT_TIME, copy],
        );
        let (mut accepted, mut answered, mut dropped) = (false, false, false);
        let deadline = Instant::now() + Duration::from_secs(30);
        while Instant::now() < deadline {
            let Some(event) = conn.poll_for_event().unwrap() else {
                std::thread::sleep(Duration::from_millis(20));
                continue;
            };
            match event {
                Event::SelectionRequest(request) if request.selection == selection => {
                    conn.change_property8(
                        PropMode::REPLACE,
                        request.requestor,
                        request.property,
                        uri_list,
                        format!("{uri}\r\n").as_bytes(),
                    )
                    .unwrap();
                    let notify = SelectionNotifyEvent {
                        response_type: SELECTION_NOTIFY_EVENT,
                        sequence: 0,
                        time: request.time,
                        requestor: request.requestor,
                        selection,
                        target: request.target,
                        property: request.property,
                    };
                    conn.send_event(false, request.requestor, EventMask::NO_EVENT, notify)
                        .unwrap();
                    conn.flush().unwrap();
                    answered = true;
                }
                Event::ClientMessage(message) if message.type_ == status => {
                    accepted = message.data.as_data32()[1] & 1 == 1;
                }
                Event::ClientMessage(message) if message.type_ == finished => {
                    return message.data.as_data32()[1] & 1 == 1;
                }
                _ => {}
            }
            if accepted && answered && !dropped {
                self.send(target, "XdndDrop", [source, 0, CURRENT_TIME, 0, 0]);
                dropped = true;
            }
        }
        false
    }

    /// Asks `window` to close, as a window manager's close button does (WM_DELETE_WINDOW).
    pub fn close(&self, window: Window) {
        let delete = self.atom("WM_DELETE_WINDOW");
        self.send(window, "WM_PROTOCOLS", [delete, CURRENT_TIME, 0, 0, 0]);
    }
}
