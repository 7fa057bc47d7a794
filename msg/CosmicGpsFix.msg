# An absolute position fix from a zenith star image (Cosmic GPS).
std_msgs/Header header
string body                  # "earth" or "moon"
float64 latitude_deg         # astronomical (Earth) or selenographic (Moon) latitude
float64 longitude_deg        # east-positive
# 2x2 covariance of (north, east) position error in m^2, row-major
float64[4] position_covariance
uint16 matched_stars         # stars identified against the catalogue
uint16 detected_stars        # stars found in the image
float64 residual_arcsec      # RMS of matched-star residuals after the fit
float64 tilt_deg             # camera tilt from the vertical that was corrected for
bool valid                   # false: no fix (too few stars, no match); fields above are then undefined
string message               # why not valid, or a short summary
