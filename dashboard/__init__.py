"""The coach dashboard (Streamlit) and the broadcaster overlay.

Pure logic lives in modules testable without Streamlit: `dashboard.history` (position history),
`dashboard.analysis` (settings, recompute with the analytics engine, tables, time series),
`dashboard.stream_client` (the background stream reader), `dashboard.recording` (recorded mode),
`dashboard.views` (plotly figures) and `dashboard.overlay` (the server's ``/overlay`` and ``/stats.json``).
``dashboard/app.py`` is the Streamlit script (``streamlit run dashboard/app.py -- --stream ws://...``).
"""

__all__: list[str] = []
