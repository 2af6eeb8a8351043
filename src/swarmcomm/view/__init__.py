"""``swarmcomm view``: a trial played in the browser, served locally or as one offline file.

- :mod:`~swarmcomm.view.record`: a trial stepped and recorded for the page;
- :mod:`~swarmcomm.view.shapes`: the task's glyphs, agent colours and the legend as JSON;
- :mod:`~swarmcomm.view.links`: each model's links of the recorded states and one agent's
  occluded lines of sight (docs/model.md section 3.3);
- :mod:`~swarmcomm.view.data`: the JSON the page reads (typed arrays in base64);
- :mod:`~swarmcomm.view.params`: a run's parameters, validated, and the page's sliders;
- :mod:`~swarmcomm.view.page`: the page, everything inline; :func:`write_html`;
- :mod:`~swarmcomm.view.server`: the Starlette app (uvicorn serves it);
- :mod:`~swarmcomm.view.guard`: what the server accepts (Host, Origin, the session's token,
  the content type, the HTTP version, the body's size and time).

The web stack (starlette, uvicorn) is imported by :mod:`~swarmcomm.view.server` and
:mod:`~swarmcomm.view.guard` alone.
"""
