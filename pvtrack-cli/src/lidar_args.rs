//! The LiDAR choices of the command line, as clap values: the library's
//! types carry no clap, so each flag has its own enum here that names the
//! same choices and converts into the library's.

use pvtrack_std::lidar::scan::ReturnSelection;
use pvtrack_std::lidar::LidarModel;

/// `--lidar`: the sensor that sent the packets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum LidarArg {
    /// Velodyne VLP-16 (Puck).
    Vlp16,
    /// RoboSense RS-LiDAR-16.
    Rs16,
    /// Hesai Pandar QT64.
    Qt64,
}

impl From<LidarArg> for LidarModel {
    fn from(arg: LidarArg) -> Self {
        match arg {
            LidarArg::Vlp16 => Self::Vlp16,
            LidarArg::Rs16 => Self::Rs16,
            LidarArg::Qt64 => Self::Qt64,
        }
    }
}

impl LidarArg {
    /// The library's model this flag names.
    pub fn model(self) -> LidarModel {
        self.into()
    }
}

/// `--returns`: which echoes of a dual-return sensor go into the scan.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum ReturnsArg {
    /// Every echo (both of a dual pair, an identical pair once).
    #[default]
    All,
    /// Only what a strongest-return sensor would report.
    Strongest,
    /// Only what a last-return sensor would report.
    Last,
}

impl From<ReturnsArg> for ReturnSelection {
    fn from(arg: ReturnsArg) -> Self {
        match arg {
            ReturnsArg::All => Self::All,
            ReturnsArg::Strongest => Self::Strongest,
            ReturnsArg::Last => Self::Last,
        }
    }
}
