"""The real record of docs/real-data.md, written from the copy statsmodels ships.

    .venv/bin/python docs/real_data.py            # writes examples/records/elnino-nino12.csv

Nino 1+2 sea-surface temperature, monthly 1950-2010 (ERSST.V3B, NOAA National Weather
Service Climate Prediction Center; public domain), `statsmodels.datasets.elnino`. Columns:
t (months since January 1950), y1 (the anomaly in degrees C against the 1950-2010 mean of
its calendar month), year, month, sst (the temperature as published)."""
import pathlib

import statsmodels.api as sm

ROOT = pathlib.Path(__file__).resolve().parents[1]
MONTHS = ["JAN", "FEB", "MAR", "APR", "MAY", "JUN", "JUL", "AUG", "SEP", "OCT", "NOV", "DEC"]


def main():
    df = sm.datasets.elnino.load_pandas().data
    sst = df[MONTHS].to_numpy()
    anomaly = sst - sst.mean(axis=0)
    out = ROOT / "examples" / "records" / "elnino-nino12.csv"
    with out.open("w") as f:
        f.write("t,y1,year,month,sst\n")
        k = 0
        for i, year in enumerate(df["YEAR"].astype(int)):
            for j in range(12):
                f.write(f"{k},{float(anomaly[i, j])!r},{year},{j + 1},{float(sst[i, j])!r}\n")
                k += 1
    print(f"{out.relative_to(ROOT)}: {k} months")


if __name__ == "__main__":
    main()
