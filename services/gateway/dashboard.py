"""The fleet dashboard at `/`: one static page that reads the REST API and the event stream
(static/dashboard.html)."""

from importlib import resources

from fastapi import APIRouter
from fastapi.responses import HTMLResponse

router = APIRouter(tags=["dashboard"])


@router.get("/", response_class=HTMLResponse, include_in_schema=False)
def read_dashboard() -> HTMLResponse:
    page = resources.files("services.gateway").joinpath("static/dashboard.html").read_text()
    return HTMLResponse(page, headers={"Referrer-Policy": "no-referrer", "Cache-Control": "no-store"})
