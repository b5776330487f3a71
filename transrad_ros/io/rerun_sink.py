"""Rerun recording of a run: the deflected beam, the load and the foundation state over time.

Rerun shows fields and time series scrubbable on one ``sim_time`` timeline, which is how the
waves radiated at the transition are best looked at; the recording is written headless to an
.rrd file and, optionally, streamed to a viewer at the same time.
"""
import atexit
import queue
import threading

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

TIMELINE = 'sim_time'
#: Foundation-law branches in the order of the core's branch indices.
BRANCHES = ('A', 'B', 'C', 'D', 'S')
_BRANCH_COLORS = ((31, 119, 180), (255, 127, 14), (214, 39, 40), (148, 103, 189),
                  (44, 160, 44))
_BEAM_COLOR = (230, 230, 230)
_PLASTIC_COLOR = (214, 39, 40)
_LOAD_COLOR = (255, 215, 0)


def _blueprint():
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Spatial2DView(origin='beam', name='beam: x [m], w [mm] (down)'),
            rrb.TimeSeriesView(origin='series', name='time series'),
            rrb.TextLogView(origin='events', name='events'),
            row_shares=(3, 2, 1)),
        collapse_panels=True)


class RerunSink:
    """Write frames, scalars and events of a run to a Rerun recording.

    In the 2D view x is along the track [m] and the settlement -w [mm] runs along Rerun's
    y axis, which points down: a downward deflection (w < 0) is drawn downwards.

    Rerun is called from a thread of the sink's own, in the order of the calls: a call
    checks and copies its arguments and returns, and Rerun's conversions (1-2 ms a frame,
    most of it holding the GIL) run while the caller's compiled code leaves the GIL free,
    not in the caller's time (the node's solver thread). Everything logged is in the
    recording after `close`, which also runs at exit.

    Parameters
    ----------
    path : str or os.PathLike or None
        The .rrd file to write; None streams only (then `url` is required).
    grid_x : array_like
        Node coordinates [m], shape (node,).
    app_id : str
        Rerun application id, which groups recordings in the viewer.
    url : str, optional
        A viewer's gRPC address, e.g. ``rerun+http://127.0.0.1:9876/proxy``, to stream to
        as well; nothing is spawned. An unreachable address costs Rerun's connection timeout
        (about 5 s) here and at `close`.
    """

    def __init__(self, path, grid_x, app_id='transrad_ros', url=None):
        sinks = [rr.FileSink(str(path))] if path is not None else []
        if url is not None:
            sinks.append(rr.GrpcSink(url))
        if not sinks:
            raise ValueError('RerunSink needs a path, a url or both')
        self.grid_x = np.asarray(grid_x, dtype=float)
        self._rec = rr.RecordingStream(app_id)
        self._rec.set_sinks(*sinks, default_blueprint=_blueprint())
        self._rec.log('beam/branch', rr.AnnotationContext([
            rr.ClassDescription(info=(index, name, color))
            for index, (name, color) in enumerate(zip(BRANCHES, _BRANCH_COLORS))]),
            static=True)
        self._closed = False
        self._error = None                  # the first exception a Rerun call raised
        self._calls = queue.SimpleQueue()   # (function, args); None: closing
        self._thread = threading.Thread(target=self._drain, name='rerun', daemon=True)
        self._thread.start()
        atexit.register(self.close)

    def _drain(self):
        while (call := self._calls.get()) is not None:
            if self._error is None:
                try:
                    call[0](*call[1])
                except Exception as error:  # noqa: B902 - raised again at close
                    self._error = error

    def _call(self, function, *args):
        """Have the sink's thread call ``function(*args)`` after the calls before it."""
        if self._closed:
            raise ValueError('RerunSink is closed')
        self._calls.put((function, args))

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()

    def _at(self, t):
        self._rec.set_time(TIMELINE, duration=float(t))

    def log_frame(self, t, w, x_load, w_pl=None, branch=None):
        """Log the beam's state at one time.

        Parameters
        ----------
        t : float
            Simulation time [s].
        w : array_like
            Displacement at the nodes [m], shape (node,).
        x_load : float
            Load position [m].
        w_pl : array_like, optional
            Plastic deformation of the foundation at the nodes [m].
        branch : array_like of int, optional
            Foundation-law branch per node, indices into `BRANCHES`.
        """
        w_mm = -1e3 * np.asarray(w, dtype=float)        # settlement: Rerun's y points down
        if w_mm.shape != self.grid_x.shape:
            raise ValueError(f'w has shape {w_mm.shape}, the grid {self.grid_x.shape}')
        self._call(self._log_frame, float(t), w_mm, float(x_load),
                   None if w_pl is None else -1e3 * np.asarray(w_pl, dtype=float),
                   None if branch is None else np.array(branch, dtype=np.uint16))

    def _log_frame(self, t, w_mm, x_load, plastic_mm, class_ids):
        beam = np.column_stack((self.grid_x, w_mm))
        self._at(t)
        self._rec.log('beam/deflection', rr.LineStrips2D([beam], colors=[_BEAM_COLOR]))
        load = (x_load, float(np.interp(x_load, self.grid_x, w_mm)))
        self._rec.log('beam/load', rr.Points2D([load], radii=[-6.0], colors=[_LOAD_COLOR],
                                               labels=['load']))
        if plastic_mm is not None:
            plastic = np.column_stack((self.grid_x, plastic_mm))
            self._rec.log('beam/plastic', rr.LineStrips2D([plastic], colors=[_PLASTIC_COLOR]))
        if class_ids is not None:
            self._rec.log('beam/branch', rr.Points2D(beam, radii=[-3.0], class_ids=class_ids))

    def log_scalar(self, name, t, value):
        """Log one sample of a time series, e.g. the displacement under the load.

        Parameters
        ----------
        name : str
            Series name, shown under ``series/``.
        t : float
            Simulation time [s].
        value : float
            The sample, in the series' own unit (say so in `name`).
        """
        self._call(self._log_scalar, f'series/{name}', float(t), float(value))

    def _log_scalar(self, entity, t, value):
        self._at(t)
        self._rec.log(entity, rr.Scalars(value))

    def log_events(self, t, texts):
        """Log discrete events (branch changes, passage starts, restarts) as text, at once.

        One ``send_columns`` for all: ``log`` takes 85 us an event, this 350 us for 20, and
        a passage over a deformed track has hundreds of events.

        Parameters
        ----------
        t : array_like
            Simulation time [s] of each event.
        texts : sequence of str
            What happened, for the viewer's text log, one per time.
        """
        t = np.asarray(t, dtype=float)
        if t.shape != (len(texts),):
            raise ValueError(f'{t.size} times for {len(texts)} events')
        if len(texts):
            self._call(self._log_events, t, list(texts))

    def _log_events(self, t, texts):
        self._rec.send_columns('events', indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                               columns=rr.TextLog.columns(text=texts, level=['INFO'] * len(texts)))

    def close(self):
        """Log what is queued, flush everything to the sinks and close them; idempotent.

        Raises
        ------
        RuntimeError
            If the viewer at `url` could not be reached (the file is complete all the
            same), or once, if a Rerun call failed (its exception the cause).
        """
        if self._closed:
            return
        self._closed = True
        atexit.unregister(self.close)
        self._calls.put(None)
        self._thread.join()
        try:
            self._rec.flush()
        finally:
            self._rec.disconnect()
        if self._error is not None:
            raise RuntimeError('a Rerun call failed') from self._error
