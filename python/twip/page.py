"""The animated page of a run (``twip view``) in a notebook: ``Run.view()`` returns a
``Page``, which Jupyter shows inline through IPython's rich display (``_repr_html_``), in an
``iframe`` of its own so that its script and style stay out of the notebook's."""

from html import escape


class Page:
    """The page's HTML (``html``), a whole self-contained document."""

    def __init__(self, html: str) -> None:
        self.html = html

    def _repr_html_(self) -> str:
        return ('<iframe style="width: 100%; height: 1000px; border: 0" srcdoc="'
                + escape(self.html, quote=True) + '"></iframe>')

    def __repr__(self) -> str:
        return f"twip.Page({len(self.html)} characters of HTML)"
